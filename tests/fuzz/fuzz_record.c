/* libFuzzer target: the stored record (pdecore/record.h), built in double and in float
 * (PDE_REAL_FLOAT). Whatever decodes must encode again, and decode ∘ encode ∘ decode is
 * stable: the same layout, parameters and measurements bit for bit, every coefficient
 * within half the step, and a second round stays within half a step again. Refusals
 * are PDE_ECORRUPT. Each input is tried as it is and resealed (its length fields and
 * CRC rewritten), so that mutations reach the checks behind the CRC. */
#include "fuzzkit.h"
#include "pdecore/record.h"

#include <math.h>

#define MAXC (PDE_RECORD_MAX_PATCHES * PDE_RECORD_PATCH_COEFS(PDE_RECORD_MAX_MODES))

static pde_real c1[MAXC], c2[MAXC], c3[MAXC];
static uint8_t b2[65536], b3[65536];

static void same_but_coefs(const pde_record *a, const pde_record *b)
{
    fk_check(a->n_patches == b->n_patches && a->present == b->present &&
             a->captured_at == b->captured_at && a->margin_source == b->margin_source &&
                 a->from_template == b->from_template,
             "the record's header changed in a round trip");
    for (int k = 0; k < PDE_REC_NKEYS; k++) {
        fk_check(a->value[k] == b->value[k], "measurement %d changed", k);
    }
    for (int p = 0; p < a->n_patches; p++) {
        const pde_record_patch *x = &a->patch[p], *y = &b->patch[p];
        fk_check(x->n_modes == y->n_modes && x->conditions == y->conditions &&
                 x->origin_mask == y->origin_mask && x->a == y->a && x->s == y->s && x->t == y->t,
                 "patch %d's parameters changed", p);
        double q = (double)b->quantum_mm;
        /* half a step, and pde_real's rounding of c - origin and back (8 ulps) */
        double ulp = PDE_REAL_IS_FLOAT ? 1.2e-7 : 2.3e-16;
        double omax = fmax(fabs((double)b->origin[0]), fmax(fabs((double)b->origin[1]), fabs((double)b->origin[2])));
        for (int i = 0; i < PDE_RECORD_PATCH_COEFS(x->n_modes); i++) {
            double u = (double)x->coef[i], v = (double)y->coef[i];
            double tol = 0.5 * q * (1 + 1e-6) + 8 * ulp * (fabs(u) + fabs(v) + omax);
            fk_check(isfinite(v) && fabs(u - v) <= tol,
                     "patch %d coefficient %d: %.9g came back as %.9g (step %.9g)", p, i, u, v, q);
        }
    }
}

static void one(const uint8_t *data, size_t size)
{
    pde_record d1, d2, d3;
    size_t need = 0;
    int e = pde_record_decode(data, size, &d1, c1, MAXC, &need);
    fk_check(e == 0 || e == PDE_ECORRUPT, "decode gave %d", e);
    if (e != 0) {
        return;
    }
    for (int p = 0; p < d1.n_patches; p++) {
        for (int i = 0; i < PDE_RECORD_PATCH_COEFS(d1.patch[p].n_modes); i++) {
            fk_check(isfinite((double)d1.patch[p].coef[i]), "a decoded coefficient is not finite");
        }
    }
    size_t len2 = 0, len3 = 0;
    e = pde_record_encode(&d1, b2, sizeof b2, &len2);
    fk_check(e == 0, "a decoded record does not encode again (%d)", e);
    e = pde_record_decode(b2, len2, &d2, c2, MAXC, NULL);
    fk_check(e == 0, "a re-encoded record does not decode (%d)", e);
    same_but_coefs(&d1, &d2);
    e = pde_record_encode(&d2, b3, sizeof b3, &len3);
    fk_check(e == 0, "the second round does not encode (%d)", e);
    e = pde_record_decode(b3, len3, &d3, c3, MAXC, NULL);
    fk_check(e == 0, "the second round does not decode (%d)", e);
    same_but_coefs(&d2, &d3);
}

static uint8_t sealed[65536];

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    one(data, size);
    if (size >= 44 && size <= 0xFFFFu) {
        memcpy(sealed, data, size);
        fk_reseal_record(sealed, size);
        one(sealed, size);
    }
    return 0;
}
