/* libFuzzer target: the outline file (fw/outline.h). An accepted outline has 3 to
 * HAL_CAPTURE_MAX_POLYGON finite points; a refusal has a one-line reason. */
#include "fuzzkit.h"
#include "fw/outline.h"
#include "hal/capture.h"

#include <math.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *text = fk_text(data, size);
    double *xy = NULL;
    int n = 0;
    char err[512] = "";
    int e = fw_outline_parse(text, size, "outline.json", &xy, &n, err, sizeof err);
    if (e == 0) {
        fk_check(n >= 3 && n <= HAL_CAPTURE_MAX_POLYGON && xy != NULL, "%d points accepted", n);
        for (int i = 0; i < 2 * n; i++) {
            fk_check(isfinite(xy[i]), "coordinate %d is not finite", i);
        }
        fk_check(memchr(data, 0, size) == NULL, "an outline with a NUL byte was accepted");
    } else {
        fk_check(xy == NULL && err[0] != '\0' && strchr(err, '\n') == NULL,
                 "a refusal without a one-line reason: \"%s\"", err);
    }
    free(xy);
    free(text);
    return 0;
}
