/*
 * The woundsim command line, as a function so that tests run it in-process:
 *   woundsim render --scene NAME|FILE.json --out DIR [--seed S] [--noise 0..3] [...]
 *   woundsim scenes [--json]
 *   woundsim suite --out DIR [--seed S] [--quick]
 *   woundsim sheet CAPTURE --png OUT.png [--cols N] [--shrink N]
 * Every command takes --help. Exit status (docs/measurements.md): 0 success, 1 failure
 * with a one-line reason on stderr, 2 usage error.
 */
#ifndef WOUNDSIM_CLI_H
#define WOUNDSIM_CLI_H

#include <stdio.h>

/* Runs the command line; out and errs receive standard output and the error lines
 * (stdout and stderr in the program). Returns the exit status. */
int woundsim_main(int argc, char **argv, FILE *out, FILE *errs);

#endif
