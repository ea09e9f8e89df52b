/* The libcamera shim (hal/libcamera.h) on a machine without a camera: the CameraManager
 * starts, lists nothing, and opening a camera gives the clear error. Skipped when the
 * build has no libcamera (pkg-config did not find it); on a machine with a camera the
 * first one opens and closes. The shim and libcamera are loaded on the first call only
 * (hal/src/libcamera_dl.c): a process that opens no libcamera camera does not pay for
 * them. */
#include "testkit.h"
#include "hal/libcamera.h"

#include <stdio.h>
#include <string.h>

/* whether a library whose path contains name is mapped into this process */
static bool mapped(const char *name)
{
    FILE *f = fopen("/proc/self/maps", "r");
    if (f == NULL) {
        return false;
    }
    char line[1024];
    bool found = false;
    while (!found && fgets(line, sizeof line, f) != NULL) {
        found = strstr(line, name) != NULL;
    }
    fclose(f);
    return found;
}

static void count(void *ctx, const char *id, const char *model)
{
    (*(int *)ctx)++;
    assert_true(id[0] != '\0');
    assert_non_null(model);
}

static void test_libcamera_without_a_camera_says_so(void **state)
{
    if (!hal_libcamera_available()) {
        hal_libcamera *c = NULL;
        char err[256] = "";
        assert_int_equal(hal_libcamera_create(NULL, &c, err, sizeof err), HAL_ENODEV);
        assert_non_null(strstr(err, "no libcamera"));
        skip();
    }
    int n = 0;
    char err[256] = "";
    assert_int_equal(hal_libcamera_list(count, &n, err, sizeof err), 0);
    hal_libcamera *c = NULL;
    int rc = hal_libcamera_create(NULL, &c, err, sizeof err);
    if (n == 0) {
        assert_int_equal(rc, HAL_ENODEV);
        assert_null(c);
        assert_string_equal(err, "libcamera found no camera");
    } else {
        assert_int_equal(rc, 0);
        hal_camera_format want = {0, 0, HAL_PIX_Y8, 8};
        rc = hal_libcamera_ops.open(c, &want);
        print_message("  %d camera(s); the first opened with %d (%s)\n", n, rc, hal_libcamera_error(c));
        hal_libcamera_destroy(c);
    }
    assert_int_equal(hal_libcamera_create("no-such-camera-id", &c, err, sizeof err), HAL_ENODEV);
    assert_non_null(strstr(err, n == 0 ? "found no camera" : "no-such-camera-id"));
}

/* runs first: nothing has called hal/libcamera.h yet */
static void test_libcamera_is_loaded_on_first_use_only(void **state)
{
    if (!hal_libcamera_available()) {
        skip();
    }
    assert_false(mapped("libcamera.so") || mapped("libwoundscan-libcamera.so"));
    int n = 0;
    char err[256] = "";
    assert_int_equal(hal_libcamera_list(count, &n, err, sizeof err), 0);
    assert_true(mapped("libwoundscan-libcamera.so"));
    assert_true(mapped("libcamera.so"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_libcamera_is_loaded_on_first_use_only),
        cmocka_unit_test(test_libcamera_without_a_camera_says_so),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
