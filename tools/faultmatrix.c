/*
 * faultmatrix: the fault matrix (tools/fmatrix.h) as a report.
 *
 *   faultmatrix [--scene NAME] [--seed S] [--markdown FILE] [--results FILE] [--quick]
 *
 * Each cell is "DEVICE:SCENE,seed=S,KNOB=VALUE" (DEVICE sim or v4l2emu). Its outcome is
 * measured (area and volume error against the truth, in % and in reported sd), WRONG (a
 * measured cell more than 5% or 3 sd off), refused (the reason, as woundscan prints
 * it), "refused, cause not named" (a refusal whose code is not one of the knob's
 * causes), or known (an open case owned elsewhere, not judged). The image motion and
 * projector gamma the capture's checks saw are shown where measured. --quick runs the
 * middle strength only. Prints the table (markdown) on stdout, with --markdown also
 * into FILE, and with --results replaces the section between the markers
 * "<!-- fault-matrix:begin -->" and "<!-- fault-matrix:end -->" of FILE with it
 * (appends the section when FILE has none). Exit status 0 when every judged cell keeps
 * the rule, 3 when some do not, 1 on a failure of the tool itself, 2 on a usage error.
 */
#include "fmatrix.h"

#include "hal/text.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define BEGIN_MARK "<!-- fault-matrix:begin -->"
#define END_MARK "<!-- fault-matrix:end -->"

static char *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return NULL;
    }
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap + 1);
    size_t got;
    while (buf != NULL && (got = fread(buf + n, 1, cap - n, f)) > 0) {
        n += got;
        if (n == cap) {
            char *nb = realloc(buf, 2 * cap + 1);
            if (nb == NULL) {
                free(buf);
                buf = NULL;
                break;
            }
            buf = nb;
            cap *= 2;
        }
    }
    fclose(f);
    if (buf != NULL) {
        buf[n] = '\0';
        *len = n;
    }
    return buf;
}

/* results: FILE's marked section replaced by table (written to FILE.tmp, renamed) */
static int replace_section(const char *path, const char *table)
{
    size_t n = 0;
    char *doc = slurp(path, &n);
    if (doc == NULL) {
        fprintf(stderr, "faultmatrix: %s: cannot be read\n", path);
        return 1;
    }
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *f = fopen(tmp, "w");
    if (f == NULL) {
        fprintf(stderr, "faultmatrix: %s: cannot be written\n", tmp);
        free(doc);
        return 1;
    }
    char *b = strstr(doc, BEGIN_MARK), *e = b != NULL ? strstr(b, END_MARK) : NULL;
    if (b != NULL && e != NULL) {
        fwrite(doc, 1, (size_t)(b - doc), f);
        fprintf(f, "%s\n%s%s", BEGIN_MARK, table, END_MARK);
        fputs(e + strlen(END_MARK), f);
    } else {
        fputs(doc, f);
        fprintf(f, "%s%s\n%s%s\n", n > 0 && doc[n - 1] != '\n' ? "\n" : "", BEGIN_MARK, table, END_MARK);
    }
    free(doc);
    if (fclose(f) != 0 || rename(tmp, path) != 0) {
        fprintf(stderr, "faultmatrix: %s: write error\n", path);
        remove(tmp);
        return 1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    const char *scene = "bowl-plane", *md = NULL, *results = NULL;
    uint64_t seed = 1;
    bool quick = false;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--scene") == 0 && i + 1 < argc) {
            scene = argv[++i];
        } else if (strcmp(argv[i], "--seed") == 0 && i + 1 < argc) {
            if (!hal_parse_u64(argv[++i], 9007199254740992ull, &seed)) {
                fprintf(stderr, "faultmatrix: --seed %s: expected an integer 0..2^53\n", argv[i]);
                return 2;
            }
        } else if (strcmp(argv[i], "--markdown") == 0 && i + 1 < argc) {
            md = argv[++i];
        } else if (strcmp(argv[i], "--results") == 0 && i + 1 < argc) {
            results = argv[++i];
        } else if (strcmp(argv[i], "--quick") == 0) {
            quick = true;
        } else {
            fprintf(stderr, "usage: faultmatrix [--scene NAME] [--seed S] [--markdown FILE] "
                            "[--results FILE] [--quick]\n");
            return 2;
        }
    }
    /* the table goes to stdout as it grows and into memory for the files */
    char *table = NULL;
    size_t table_len = 0;
    FILE *mem = open_memstream(&table, &table_len);
    if (mem == NULL) {
        fprintf(stderr, "faultmatrix: out of memory\n");
        return 1;
    }
    FILE *out[2] = {stdout, mem};
    char spec[320];
    fm_spec(spec, sizeof spec, scene, (unsigned long long)seed, NULL, NULL);
    fm_cell base;
    fm_run(spec, &base);
    if (!base.measured) {
        fprintf(stderr, "faultmatrix: %s without a fault: %s\n", spec, base.why);
        return 1;
    }
    time_t now = time(NULL);
    char date[32];
    strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", gmtime(&now));
    for (int o = 0; o < 2; o++) {
        fprintf(out[o], "### Fault matrix: %s (faultmatrix%s, %s)\n\n", spec, quick ? " --quick" : "", date);
        fprintf(out[o], "Each knob through `woundscan measure`'s pipeline (tools/fmatrix.h). Errors against "
                        "the simulator's truth; sd as reported. WRONG: a measured cell more than 5%% or "
                        "3 sd off; \"cause not named\": a refusal whose code is not one of the knob's "
                        "causes. Image motion and gamma: what the capture's checks saw "
                        "(fw/framecheck.h).\n\n");
        fm_header(out[o]);
        fm_row(out[o], NULL, NULL, &base);
        fflush(out[o]);
    }
    int n = 0, nbad = 0, nright = 0, nrefused = 0, nknown = 0;
    for (int k = 0; k < FM_NKNOBS; k++) {
        for (int s = quick ? 1 : 0; s < (quick ? 2 : 3); s++) {
            const fm_knob *kb = &g_fm_knobs[k];
            fm_spec(spec, sizeof spec, scene, (unsigned long long)seed, kb, kb->value[s]);
            fm_cell c;
            fm_run(spec, &c);
            enum fm_verdict v = fm_judge(kb, &c);
            n++;
            nbad += v == FM_WRONG || v == FM_UNNAMED;
            nright += v == FM_RIGHT;
            nrefused += v == FM_NAMED;
            nknown += v == FM_KNOWN;
            for (int o = 0; o < 2; o++) {
                fm_row(out[o], kb, kb->value[s], &c);
                fflush(out[o]);
            }
        }
    }
    for (int o = 0; o < 2; o++) {
        fprintf(out[o], "\n%d cells: %d measured right, %d refused naming the cause, %d WRONG or "
                        "refused without naming it, %d known (not judged).\n", n, nright, nrefused,
                nbad, nknown);
    }
    fclose(mem);
    int rc = 0;
    if (md != NULL) {
        FILE *f = fopen(md, "w");
        if (f == NULL || fputs(table, f) < 0 || fclose(f) != 0) {
            fprintf(stderr, "faultmatrix: %s: cannot be written\n", md);
            rc = 1;
        }
    }
    if (rc == 0 && results != NULL) {
        rc = replace_section(results, table);
    }
    free(table);
    return rc != 0 ? rc : nbad > 0 ? 3 : 0;
}
