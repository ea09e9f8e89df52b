/* libFuzzer target: the capture manifest. Each input is written as capture.json into a
 * scratch directory that holds the files of a simulated capture ($FUZZ_CAPTURE, linked
 * in at start), so that an accepted manifest goes on to the checks of every listed file.
 * An accepted capture must validate and write. */
#include "fuzzkit.h"
#include "hal/capture.h"

#include <dirent.h>
#include <sys/stat.h>

static hal_capture g_cap;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    const char *src = getenv("FUZZ_CAPTURE");
    DIR *d = src != NULL ? opendir(src) : NULL;
    for (struct dirent *e = d != NULL ? readdir(d) : NULL; e != NULL; e = readdir(d)) {
        if (e->d_name[0] == '.' || strcmp(e->d_name, HAL_CAPTURE_MANIFEST) == 0) {
            continue;
        }
        char from[4400];
        snprintf(from, sizeof from, "%s/%s", src, e->d_name);
        if (link(from, fk_path(e->d_name)) != 0) {
            /* another file system: copy */
            FILE *in = fopen(from, "rb");
            FILE *out = fopen(fk_path(e->d_name), "wb");
            char buf[65536];
            size_t n;
            while (in != NULL && out != NULL && (n = fread(buf, 1, sizeof buf, in)) > 0) {
                fwrite(buf, 1, n, out);
            }
            if (in != NULL) fclose(in);
            if (out != NULL) fclose(out);
        }
    }
    if (d != NULL) {
        closedir(d);
    }
    mkdir(fk_path("back"), 0700);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fk_write(HAL_CAPTURE_MANIFEST, data, size);
    char err[512] = "";
    int e = hal_capture_read(fk_dir(), &g_cap, err, sizeof err);
    fk_check(e <= 0, "hal_capture_read returned %d", e);
    fk_check(e == 0 || (err[0] != '\0' && strchr(err, '\n') == NULL),
             "a refusal (%d) without a one-line reason: \"%s\"", e, err);
    if (e == 0) {
        fk_check(hal_capture_validate(&g_cap, err, sizeof err) == 0, "read but not valid: %s", err);
        int w = hal_capture_write_manifest(fk_path("back"), &g_cap, err, sizeof err);
        fk_check(w == 0, "an accepted capture does not write: %s", err);
        /* the written manifest parses and validates (its files are not in back/) */
        hal_capture_free(&g_cap);
    }
    return 0;
}
