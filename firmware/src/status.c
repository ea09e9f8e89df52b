/*
 * Status codes of the three families (pdecore, HAL, firmware) in the user's words.
 */
#include "fw/status.h"

#include "hal/hal.h"
#include "pdecore/pde.h"

#include <stdarg.h>
#include <stdio.h>

const char *fw_status_message(int code)
{
    switch (code) {
    case 0: return "no error";
    /* -22 is PDE_EINVAL and HAL_EINVAL alike */
    case PDE_EINVAL: return "a setting or argument is out of its allowed range";
    /* pdecore */
    case PDE_ENOSPC: return "a working buffer is too small";
    case PDE_EDOM: return "the data hold values that are not numbers";
    case PDE_ERANGE: return "a result is too large to represent";
    case PDE_ESINGULAR: return "the equations have no unique solution (singular or ill-conditioned)";
    case PDE_EDEGEN: return "the geometry is degenerate (no area, or points in a line)";
    case PDE_ECONV: return "the iteration did not converge";
    case PDE_EORDER: return "the inputs came in an order this step cannot take";
    case PDE_EUNSUP: return "this step does not handle such input";
    case PDE_ECORRUPT: return "stored data failed its check (damaged, or an unknown version)";
    case PDE_EEMPTY: return "there is nothing to work on (no valid samples)";
    /* HAL */
    case HAL_EIO: return "the device reported an input/output error";
    case HAL_EAGAIN: return "no frame was ready yet";
    case HAL_EINTR: return "the operation was interrupted";
    case HAL_ENOMEM: return "the device could not provide frame buffers";
    case HAL_EBUSY: return "the device is busy (already streaming, or open elsewhere)";
    case HAL_ENODEV: return "there is no such device";
    case HAL_ETIMEDOUT: return "no frame arrived in time";
    case HAL_EEND: return "the recorded sequence has no more frames";
    case HAL_ESTATE: return "the device cannot do that in its present state";
    case HAL_EFORMAT: return "the data are malformed (a capture or frame file)";
    /* firmware */
    case FW_ENOMEM: return "out of memory";
    case FW_EIO: return "a file could not be read or written";
    case FW_ECOVERAGE: return "too little of the scan could be decoded, scan again";
    case FW_ENOOUTLINE: return "trace the wound (--outline FILE) or use --auto-margin";
    case FW_EDEVICE: return "the device's description does not match what it delivers";
    case FW_ESYNC: return "the frames do not fit the patterns (moved, or out of step), scan again";
    case FW_EUSAGE: return "the program cannot use this input";
    case FW_EINVAL: return "the record store cannot take this value";
    case FW_ENOENT: return "no such patient or wound in the record store";
    case FW_EBUSY: return "the record store is in use by another program, try again";
    case FW_EFULL: return "the disk is full, nothing was stored";
    case FW_ECORRUPT: return "the file is not a WoundScan record store, or it is damaged";
    case FW_EVERSION: return "the record store was written by a newer WoundScan";
    case FW_EEXIST: return "the wound is already recorded with another patient or aetiology";
    case FW_EMOVED: return "the scanner or the patient moved during the scan, hold still and scan again";
    case FW_EDARK: return "too little projector light reached the camera";
    case FW_EBLURRED: return "the scan is out of focus or blurred";
    case FW_ESATURATED: return "the camera saturated: too bright";
    case FW_ENOFORECAST: return "the visits do not support a forecast of the wound's shape";
    case FW_EOFFEDGE: return "the outline misses the wound's edge, trace it again or confirm the proposed edge";
    case FW_ESTEP: return "the projector and camera are out of step, check the projector's sync and latency and scan again";
    case FW_EGAMMA: return "the projector's light is not linear (an uncorrected gamma), calibrate the projector and scan again";
    case FW_EDAMAGED: return "the camera's frames came damaged, check the camera's connection and scan again";
    case FW_ELOST: return "the camera lost frames too often, check the camera's connection and load and scan again";
    default: return "an unexpected internal error occurred";
    }
}

int fw_fail(char *err, size_t errlen, int code, const char *fmt, ...)
{
    if (err == NULL || errlen == 0) {
        return code;
    }
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
    if (n < 0) {
        err[0] = '\0';
        n = 0;
    }
    if ((size_t)n < errlen) {
        snprintf(err + n, errlen - (size_t)n, "%s%s", n > 0 ? ": " : "", fw_status_message(code));
    }
    return code;
}
