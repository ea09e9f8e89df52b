/*
 * woundscan's commands for real hardware, each in its own file:
 *   woundscan devices [--dev DIR]          (firmware/src/cmd_devices.c)
 *   woundscan calibrate-latency DEVICE ... (firmware/src/cmd_latency.c)
 * Each takes main's argc/argv (argv[1] is the command) and returns the exit status:
 * 0 success, 1 failure with one line on stderr, 2 usage error.
 */
#ifndef WOUNDSCAN_FW_CMD_HW_H
#define WOUNDSCAN_FW_CMD_HW_H

int fw_cmd_devices(int argc, char **argv);
int fw_cmd_calibrate_latency(int argc, char **argv);

/* The usage lines of these commands and of measure's hardware options. */
extern const char fw_cmd_hw_usage[];

#endif
