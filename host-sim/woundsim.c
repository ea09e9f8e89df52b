/*
 * woundsim: the simulator's command line (host-sim/src/cli.c does the work, so that the
 * tests can run it in-process).
 */
#include <stdio.h>

#include "sim/cli.h"

int main(int argc, char **argv)
{
    return woundsim_main(argc, argv, stdout, stderr);
}
