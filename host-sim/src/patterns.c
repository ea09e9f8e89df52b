/*
 * Pattern sets by name or from a file, for woundsim and the sim backend (sim/export.h).
 */
#include "sim/export.h"
#include "sim/util.h"

#include <stdio.h>
#include <string.h>

#include "hal/capture.h"

int sim_patterns_resolve(const char *arg, const pde_rig *rig, pde_pattern *out, int cap, int *count,
                         char *err, size_t errlen)
{
    const int pw = rig->projector.width, ph = rig->projector.height;
    *count = 0;
    int n = 0;
    int rc = pde_pattern_named_set(arg, pw, ph, NULL, 0, &n);
    bool named = false;
    for (int i = 0; i < pde_pattern_named_set_count(); i++) {
        named = named || strcmp(arg, pde_pattern_named_set_name(i)) == 0;
    }
    if (named) {
        if (rc != 0 || n > cap) {
            return sim_fail(err, errlen, "%s: the set does not fit a %dx%d projector", arg, pw, ph);
        }
        if (pde_pattern_named_set(arg, pw, ph, out, cap, &n) != 0) {
            return sim_fail(err, errlen, "%s: the set could not be built", arg);
        }
    } else {
        FILE *f = fopen(arg, "rb");
        if (f == NULL) {
            char names[400] = "";
            for (int i = 0; i < pde_pattern_named_set_count(); i++) {
                size_t used = strlen(names);
                snprintf(names + used, sizeof names - used, "%s%s", i ? ", " : "", pde_pattern_named_set_name(i));
            }
            return sim_fail(err, errlen, "%s: neither a named set (%s) nor a readable file", arg, names);
        }
        fclose(f);
        char inner[512];
        if (hal_patterns_read(arg, out, cap, &n, inner, sizeof inner) != 0) {
            return sim_fail(err, errlen, "%s", inner);
        }
    }
    for (int k = 0; k < n; k++) {
        if (pde_pattern_check(&out[k], pw, ph) != 0) {
            return sim_fail(err, errlen, "%s: pattern %d is out of range for a %dx%d projector", arg, k, pw, ph);
        }
    }
    *count = n;
    return 0;
}
