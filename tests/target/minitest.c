/* The target test runner's body: runs each test, prints cmocka's lines. */
#include "minitest.h"

jmp_buf minitest_jmp;
int minitest_skipped;

/* 0 passed, 1 failed, 2 skipped, 3 setup error */
static int run_one(const struct CMUnitTest *t, void *state)
{
    int jumped = setjmp(minitest_jmp);
    if (jumped != 0) {
        return jumped;
    }
    if (t->setup_func != NULL && t->setup_func(&state) != 0) {
        return 3;
    }
    t->test_func(&state);
    if (t->teardown_func != NULL) {
        t->teardown_func(&state);
    }
    return 0;
}

int minitest_run(const char *group, const struct CMUnitTest *tests, size_t n,
                 CMFixtureFunction setup, CMFixtureFunction teardown)
{
    void *group_state = NULL;
    size_t failed = 0, skipped = 0;
    printf("[==========] %s: Running %u test(s).\n", group, (unsigned)n);
    if (setup != NULL && setup(&group_state) != 0) {
        printf("[  ERROR   ] %s: group setup failed\n", group);
        printf("[  FAILED  ] %u test(s), listed below:\n", (unsigned)n);
        return (int)n;
    }
    for (size_t i = 0; i < n; i++) {
        void *state = tests[i].initial_state != NULL ? tests[i].initial_state : group_state;
        printf("[ RUN      ] %s\n", tests[i].name);
        minitest_skipped = 0;
        switch (run_one(&tests[i], state)) {
        case 0: printf("[       OK ] %s\n", tests[i].name); break;
        case 2: printf("[  SKIPPED ] %s\n", tests[i].name); skipped++; break;
        case 3: printf("[  ERROR   ] %s\n", tests[i].name); failed++; break;
        default: printf("[  FAILED  ] %s\n", tests[i].name); failed++; break;
        }
    }
    if (teardown != NULL) {
        teardown(&group_state);
    }
    printf("[==========] %s: %u test(s) run.\n", group, (unsigned)n);
    printf("[  PASSED  ] %u test(s).\n", (unsigned)(n - failed - skipped));
    if (skipped) {
        printf("[  SKIPPED ] %u test(s)\n", (unsigned)skipped);
    }
    if (failed) {
        printf("[  FAILED  ] %u test(s), listed below:\n", (unsigned)failed);
    }
    return (int)failed;
}
