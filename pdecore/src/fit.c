/*
 * The robust polynomial surface fit (pdecore/fit.h): Tukey-weighted IRLS, normal
 * equations summed by runs of equal v, solved by pde_linalg_lu.
 */
#include "pdecore/fit.h"
#include "pdecore/linalg.h"

static int terms_of(int degree)
{
    return (degree + 1) * (degree + 2) / 2;
}

/* The exponents of term q: degree by degree, u's power first. */
static void term(int q, int *a, int *b)
{
    int d = 0;
    while (q > d) {
        q -= d + 1;
        d++;
    }
    *a = d - q;
    *b = q;
}

size_t pde_fit_workspace_size(int n)
{
    if (n < 1) {
        return 0;
    }
    return 2u * pde_align_up((size_t)n * sizeof(pde_real));
}

void pde_fit_row(const pde_fit_poly *f, pde_real v, pde_real pa[PDE_FIT_MAX_DEGREE + 1])
{
    pde_real vp[PDE_FIT_MAX_DEGREE + 1];
    vp[0] = PDE_R(1);
    for (int b = 1; b <= f->degree; b++) {
        vp[b] = vp[b - 1] * v;
    }
    for (int a = 0; a <= f->degree; a++) {
        pa[a] = PDE_R(0);
    }
    for (int q = 0; q < f->terms; q++) {
        int a, b;
        term(q, &a, &b);
        pa[a] += f->c[q] * vp[b];
    }
}

pde_real pde_fit_eval_row(const pde_fit_poly *f, const pde_real pa[PDE_FIT_MAX_DEGREE + 1],
                          pde_real u)
{
    pde_real z = pa[f->degree];
    for (int a = f->degree - 1; a >= 0; a--) {
        z = z * u + pa[a];
    }
    return z;
}

pde_real pde_fit_eval(const pde_fit_poly *f, pde_real u, pde_real v)
{
    pde_real pa[PDE_FIT_MAX_DEGREE + 1];
    pde_fit_row(f, v, pa);
    return pde_fit_eval_row(f, pa, u);
}

/* k-th smallest of v[0..n-1] (reorders v) */
static pde_real select_kth(pde_real *v, int n, int k)
{
    int lo = 0, hi = n - 1;
    while (lo < hi) {
        pde_real piv = v[(lo + hi) / 2];
        int i = lo, j = hi;
        while (i <= j) {
            while (v[i] < piv) {
                i++;
            }
            while (v[j] > piv) {
                j--;
            }
            if (i <= j) {
                pde_real t = v[i];
                v[i] = v[j];
                v[j] = t;
                i++;
                j--;
            }
        }
        if (k <= j) {
            hi = j;
        } else if (k >= i) {
            lo = i;
        } else {
            break;
        }
    }
    return v[k];
}

int pde_fit_robust(const pde_real *u, const pde_real *v, const pde_real *z, int n,
                   const pde_fit_params *params, pde_fit_poly *out, void *work,
                   size_t work_bytes)
{
    pde_fit_params p;
    pde_memset(&p, 0, sizeof(p));
    if (params != NULL) {
        p = *params;
    }
    int degree = p.degree == 0 ? 4 : p.degree;
    int solves = p.solves == 0 ? 4 : p.solves;
    if (u == NULL || v == NULL || z == NULL || out == NULL || degree < 1 ||
        degree > PDE_FIT_MAX_DEGREE || solves < 1 || !pde_isfinite(p.floor) ||
        p.floor < PDE_R(0) || !pde_isfinite(p.settle) || p.settle < PDE_R(0)) {
        return PDE_EINVAL;
    }
    const int nt = terms_of(degree);
    if (n < nt) {
        return PDE_EINVAL;
    }
    if (work == NULL || work_bytes < pde_fit_workspace_size(n)) {
        return PDE_ENOSPC;
    }
    pde_real *res = (pde_real *)work;
    pde_real *absr = res + pde_align_up((size_t)n * sizeof(pde_real)) / sizeof(pde_real);

    pde_real zm = PDE_R(0);
    for (int k = 0; k < n; k++) {
        zm += z[k];
    }
    zm /= (pde_real)n;

    pde_fit_poly f;
    pde_memset(&f, 0, sizeof(f));
    f.degree = degree;
    f.terms = nt;
    pde_real cut = PDE_R(0); /* Tukey's c; 0: unweighted */
    pde_real scale = PDE_R(0);
    for (int it = 0; it < solves; it++) {
        pde_real A[PDE_FIT_MAX_TERMS * PDE_FIT_MAX_TERMS], b[PDE_FIT_MAX_TERMS];
        int piv[PDE_FIT_MAX_TERMS];
        for (int q = 0; q < nt * nt; q++) {
            A[q] = PDE_R(0);
        }
        for (int q = 0; q < nt; q++) {
            b[q] = PDE_R(0);
        }
        int used = 0;
        for (int k = 0; k < n;) {
            const pde_real vr = v[k];
            /* this run's moments: M[p] = sum w u^p (p <= 2 degree), N[p] = sum w z u^p */
            pde_real M[2 * PDE_FIT_MAX_DEGREE + 1], N[PDE_FIT_MAX_DEGREE + 1];
            for (int q = 0; q <= 2 * degree; q++) {
                M[q] = PDE_R(0);
            }
            for (int q = 0; q <= degree; q++) {
                N[q] = PDE_R(0);
            }
            for (; k < n && v[k] == vr; k++) {
                pde_real w = PDE_R(1);
                if (cut > PDE_R(0)) {
                    pde_real r = res[k] / cut;
                    if (!(pde_fabs(r) < PDE_R(1))) {
                        continue;
                    }
                    w = (PDE_R(1) - r * r) * (PDE_R(1) - r * r);
                }
                pde_real up = w, zk = z[k] - zm;
                for (int q = 0; q <= 2 * degree; q++) {
                    M[q] += up;
                    if (q <= degree) {
                        N[q] += up * zk;
                    }
                    up *= u[k];
                }
                used++;
            }
            if (M[0] == PDE_R(0)) {
                continue;
            }
            pde_real vp[2 * PDE_FIT_MAX_DEGREE + 1];
            vp[0] = PDE_R(1);
            for (int q = 1; q <= 2 * degree; q++) {
                vp[q] = vp[q - 1] * vr;
            }
            for (int q = 0; q < nt; q++) {
                int a, bb;
                term(q, &a, &bb);
                b[q] += vp[bb] * N[a];
                for (int r = q; r < nt; r++) {
                    int a2, b2;
                    term(r, &a2, &b2);
                    A[q * nt + r] += vp[bb + b2] * M[a + a2];
                }
            }
        }
        if (used < nt) {
            return PDE_EEMPTY;
        }
        pde_real tr = PDE_R(0);
        for (int q = 0; q < nt; q++) {
            for (int r = 0; r < q; r++) {
                A[q * nt + r] = A[r * nt + q];
            }
            tr += A[q * nt + q];
        }
        const pde_real ridge = PDE_R(64) * PDE_REAL_EPS * tr / (pde_real)nt;
        for (int q = 0; q < nt; q++) {
            A[q * nt + q] += ridge;
        }
        if (!(tr > PDE_R(0)) || pde_linalg_lu(nt, A, nt, piv) != 0) {
            return PDE_ESINGULAR;
        }
        /* a pivot the ridge makes up most of: the samples do not determine the surface */
        for (int q = 0; q < nt; q++) {
            if (!(pde_fabs(A[q * nt + q]) > PDE_R(4) * ridge)) {
                return PDE_ESINGULAR;
            }
        }
        (void)pde_linalg_lu_solve(nt, A, nt, piv, b, 1, 1);
        for (int q = 0; q < nt; q++) {
            f.c[q] = b[q];
        }
        /* the residuals, a run of equal v at a time */
        for (int k = 0; k < n;) {
            const pde_real vr = v[k];
            pde_real pa[PDE_FIT_MAX_DEGREE + 1];
            pde_fit_row(&f, vr, pa);
            for (; k < n && v[k] == vr; k++) {
                res[k] = z[k] - zm - pde_fit_eval_row(&f, pa, u[k]);
                absr[k] = pde_fabs(res[k]);
            }
        }
        pde_real prev = scale;
        scale = pde_fmax(PDE_R(1.4826) * select_kth(absr, n, n / 2), p.floor);
        f.used = used;
        f.solves = it + 1;
        if (it + 1 == solves ||
            (p.settle > PDE_R(0) && it >= 2 && pde_fabs(scale - prev) <= p.settle * scale)) {
            break;
        }
        cut = PDE_R(4.685) * scale;
    }
    f.c[0] += zm;
    f.scale = scale;
    *out = f;
    return 0;
}
