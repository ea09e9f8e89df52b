/*
 * Bloor-Wilson PDE patches (pdecore/bw.h): plans of per-mode 4x4 inverses, the solve
 * from sampled condition curves (direct DFT, remainder term), evaluation, tessellation,
 * area, enclosed volume and centroid. The 3D solid map is in bw_solid.c.
 */
#include "pdecore/bw.h"
#include "pdecore/linalg.h"
#include "pdecore/pdmath.h"

/* ---- basis functions ------------------------------------------------------------- */

/* Power-series terms of the cosh/sinh basis: enough for |alpha y| <= 1 to below eps^2,
 * derivatives of order 4 included. */
#define SERIES_TERMS 12

/* phi[j][i]: the j-th u-derivative (j <= jmax <= 4) of basis function i of the
 * cosh/sinh basis of rate al (< PDE_BW_SMALL_AN) at u; y = u - 1/2.
 * psi_1 = sum al^2k y^2k/(2k)!, psi_2 = sum al^2k y^(2k+1)/(2k+1)!,
 * psi_3 = sum al^2k y^(2k+2)/(2k+1)!, psi_4 = sum 6(k+1) al^2k y^(2k+3)/(2k+3)!. */
static void basis_small(pde_real al, pde_real u, int jmax, pde_real phi[][4])
{
    const pde_real y = u - PDE_R(0.5);
    pde_real yp[2 * SERIES_TERMS + 4];
    yp[0] = PDE_R(1);
    for (int q = 1; q < 2 * SERIES_TERMS + 4; q++) {
        yp[q] = yp[q - 1] * y;
    }
    for (int j = 0; j <= jmax; j++) {
        for (int i = 0; i < 4; i++) {
            phi[j][i] = PDE_R(0);
        }
    }
    const pde_real a2 = al * al;
    pde_real apow = PDE_R(1);    /* al^2k */
    pde_real f2k = PDE_R(1);     /* 1/(2k)! */
    for (int k = 0; k < SERIES_TERMS; k++) {
        const pde_real k2 = (pde_real)(2 * k);
        const pde_real f2k1 = f2k / (k2 + PDE_R(1));
        const pde_real f2k3 = f2k1 / ((k2 + PDE_R(2)) * (k2 + PDE_R(3)));
        const pde_real c[4] = {apow * f2k, apow * f2k1, apow * f2k1,
                               apow * PDE_R(6) * (pde_real)(k + 1) * f2k3};
        const int m0 = 2 * k;
        for (int i = 0; i < 4; i++) {
            const int m = m0 + i;
            pde_real ff = PDE_R(1);   /* m (m-1) ... (m-j+1) */
            for (int j = 0; j <= jmax && j <= m; j++) {
                phi[j][i] += c[i] * ff * yp[m - j];
                ff *= (pde_real)(m - j);
            }
        }
        apow *= a2;
        f2k = f2k1 / (k2 + PDE_R(2));
        if (apow * f2k <= PDE_REAL_EPS * PDE_REAL_EPS) {
            break;
        }
    }
}

/* The scaled exponential basis of rate al at u, with e1 = e^{al(u-1)}, e2 = e^{-al u}. */
static void basis_exp(pde_real al, pde_real u, pde_real e1, pde_real e2, int jmax,
                      pde_real phi[][4])
{
    pde_real p = PDE_R(1), pm = PDE_R(0);   /* al^j, al^(j-1) */
    pde_real q = PDE_R(1), qm = PDE_R(0);   /* (-al)^j, (-al)^(j-1) */
    for (int j = 0; j <= jmax; j++) {
        const pde_real jj = (pde_real)j;
        phi[j][0] = p * e1;
        phi[j][1] = (p * u + jj * pm) * e1;
        phi[j][2] = q * e2;
        phi[j][3] = (q * u + jj * qm) * e2;
        pm = p;
        p *= al;
        qm = q;
        q *= -al;
    }
}

static void basis_any(pde_real al, pde_real u, int jmax, pde_real phi[][4])
{
    if (al < PDE_BW_SMALL_AN) {
        basis_small(al, u, jmax, phi);
    } else {
        basis_exp(al, u, pde_exp(al * (u - PDE_R(1))), pde_exp(-al * u), jmax, phi);
    }
}

int pde_bw_basis(pde_real a, int n, pde_real u, int deriv, pde_real phi[4])
{
    if (phi == NULL) {
        return PDE_EINVAL;
    }
    pde_real tab[5][4];
    int err = pde_bw_basis_derivs(a, n, u, deriv, tab);
    if (err) {
        return err;
    }
    for (int i = 0; i < 4; i++) {
        phi[i] = tab[deriv][i];
    }
    return 0;
}

int pde_bw_basis_derivs(pde_real a, int n, pde_real u, int dmax, pde_real phi[][4])
{
    if (phi == NULL || n < 0 || n > PDE_BW_MAX_N + 1 || dmax < 0 || dmax > 4) {
        return PDE_EINVAL;
    }
    if (!pde_isfinite(a) || !pde_isfinite(u)) {
        return PDE_EDOM;
    }
    if (!(a > PDE_R(0))) {
        return PDE_EINVAL;
    }
    basis_any(a * (pde_real)n, u, dmax, phi);
    return 0;
}

/* ---- plans --------------------------------------------------------------------------- */

/* Row k of the condition set: basis (or its u-derivative) at the condition's u. */
static void condition_point(int conditions, pde_real s, pde_real t, int k, pde_real *u,
                            int *deriv)
{
    if (conditions == PDE_BW_POSITIONAL) {
        const pde_real us[4] = {PDE_R(0), s, t, PDE_R(1)};
        *u = us[k];
        *deriv = 0;
    } else {
        *u = k < 2 ? PDE_R(0) : PDE_R(1);
        *deriv = k & 1;
    }
}

/* The row-equilibrated 4x4 system of rate al: m = D B, rowscale = diag(D). */
static int mode_system(pde_real al, int conditions, pde_real s, pde_real t, pde_real m[16],
                       pde_real rowscale[4])
{
    for (int k = 0; k < 4; k++) {
        pde_real u, tab[2][4];
        int d;
        condition_point(conditions, s, t, k, &u, &d);
        basis_any(al, u, d, tab);
        pde_real big = PDE_R(0);
        for (int i = 0; i < 4; i++) {
            big = pde_fmax(big, pde_fabs(tab[d][i]));
        }
        if (!(big > PDE_R(0)) || !pde_isfinite(big)) {
            return PDE_ESINGULAR;
        }
        rowscale[k] = PDE_R(1) / big;
        for (int i = 0; i < 4; i++) {
            m[k * 4 + i] = tab[d][i] * rowscale[k];
        }
    }
    return 0;
}

static int check_conditions(int conditions, pde_real *s, pde_real *t)
{
    if (conditions != PDE_BW_POSITIONAL && conditions != PDE_BW_TANGENT) {
        return PDE_EINVAL;
    }
    if (conditions == PDE_BW_POSITIONAL) {
        if (!pde_isfinite(*s) || !pde_isfinite(*t)) {
            return PDE_EDOM;
        }
        if (!(*s > PDE_R(0) && *s < *t && *t < PDE_R(1))) {
            return PDE_EINVAL;
        }
    } else {
        *s = PDE_R(0);
        *t = PDE_R(1);
    }
    return 0;
}

int pde_bw_condition(pde_real alpha, int conditions, pde_real s, pde_real t, pde_real *cond)
{
    if (cond == NULL) {
        return PDE_EINVAL;
    }
    if (!pde_isfinite(alpha)) {
        return PDE_EDOM;
    }
    if (!(alpha >= PDE_R(0)) || alpha > PDE_R(1000)) {
        return PDE_EINVAL;
    }
    int err = check_conditions(conditions, &s, &t);
    if (err) {
        return err;
    }
    pde_real m[16], rowscale[4], work[40]; /* >= pde_linalg_cond1_workspace_size(4) */
    *cond = pde_inf();
    err = mode_system(alpha, conditions, s, t, m, rowscale);
    if (err) {
        return err;
    }
    return pde_linalg_cond1(4, m, 4, work, sizeof work, cond);
}

int pde_bw_plan_init(pde_bw_plan *plan, pde_real a, int N, int conditions, pde_real s,
                     pde_real t)
{
    if (plan == NULL || N < 1 || N > PDE_BW_MAX_N) {
        return PDE_EINVAL;
    }
    if (!pde_isfinite(a)) {
        return PDE_EDOM;
    }
    int err = check_conditions(conditions, &s, &t);
    if (err) {
        return err;
    }
    if (!(a > PDE_R(0)) || !(a * (pde_real)(N + 1) <= PDE_R(1000))) {
        return PDE_EINVAL;
    }
    pde_bw_plan p;
    p.a = a;
    p.N = N;
    p.conditions = conditions;
    p.s = s;
    p.t = t;
    p.cond_max = PDE_R(0);
    const pde_real cond_limit = PDE_R(0.01) / PDE_REAL_EPS;
    for (int n = 0; n <= N + 1; n++) {
        pde_real m[16], rowscale[4], inv[16], work[40];
        err = mode_system(a * (pde_real)n, conditions, s, t, m, rowscale);
        if (err) {
            return err;
        }
        pde_real cond;
        err = pde_linalg_cond1(4, m, 4, work, sizeof work, &cond);
        if (err == PDE_ESINGULAR || (err == 0 && !(cond <= cond_limit))) {
            return PDE_ESINGULAR;
        }
        if (err) {
            return err;
        }
        err = pde_linalg_inverse(4, m, 4, inv, 4, work, sizeof work);
        if (err) {
            return err;
        }
        /* (D B)^-1 D: takes the unscaled condition values */
        for (int i = 0; i < 4; i++) {
            for (int k = 0; k < 4; k++) {
                p.inv[n][i * 4 + k] = inv[i * 4 + k] * rowscale[k];
            }
        }
        p.cond[n] = cond;
        p.cond_max = pde_fmax(p.cond_max, cond);
    }
    for (int n = N + 2; n < PDE_BW_MAX_N + 2; n++) {
        for (int i = 0; i < 16; i++) {
            p.inv[n][i] = PDE_R(0);
        }
        p.cond[n] = PDE_R(0);
    }
    *plan = p;
    return 0;
}


static bool plan_ok(const pde_bw_plan *plan)
{
    return plan != NULL && plan->N >= 1 && plan->N <= PDE_BW_MAX_N && plan->a > PDE_R(0) &&
           (plan->conditions == PDE_BW_POSITIONAL || plan->conditions == PDE_BW_TANGENT);
}

int pde_bw_cardinal(const pde_bw_plan *plan, int n, pde_real u, int deriv, pde_real g[4])
{
    if (!plan_ok(plan) || g == NULL || n < 0 || n > plan->N + 1 || deriv < 0 || deriv > 4) {
        return PDE_EINVAL;
    }
    if (!pde_isfinite(u)) {
        return PDE_EDOM;
    }
    if (!(u >= PDE_R(0) && u <= PDE_R(1))) {
        return PDE_EINVAL;
    }
    pde_real tab[5][4];
    basis_any(plan->a * (pde_real)n, u, deriv, tab);
    for (int k = 0; k < 4; k++) {
        g[k] = PDE_R(0);
        for (int i = 0; i < 4; i++) {
            g[k] += tab[deriv][i] * plan->inv[n][4 * i + k];
        }
    }
    return 0;
}

/* ---- angles ---------------------------------------------------------------------------- */

/* A direction v, either real or exactly 2*pi*j/den (den > 0). */
typedef struct angle {
    pde_real v;
    int j, den;
} angle;

/* cos(m v), sin(m v), with the angle reduced to (-pi, pi] in integers when exact. */
static void angle_mode(const angle *a, int m, pde_real *c, pde_real *s)
{
    if (a->den > 0) {
        long long idx = ((long long)a->j * (long long)m) % a->den;
        if (idx < 0) {
            idx += a->den;
        }
        if (2 * idx > a->den) {
            idx -= a->den;
        }
        pde_sincos(PDE_TWO_PI * (pde_real)idx / (pde_real)a->den, s, c);
    } else {
        pde_sincos((pde_real)m * a->v, s, c);
    }
}

/* cos/sin of successive multiples: the angle-addition recurrence, restarted from a
 * direct evaluation every 8 modes so the error stays a few eps. */
typedef struct trig_iter {
    const angle *a;
    pde_real c1, s1, c, s;
    int m;
} trig_iter;

static void trig_start(trig_iter *it, const angle *a, int m0)
{
    it->a = a;
    it->m = m0;
    angle_mode(a, 1, &it->c1, &it->s1);
    angle_mode(a, m0, &it->c, &it->s);
}

static void trig_next(trig_iter *it)
{
    it->m++;
    if ((it->m & 7) == 0) {
        angle_mode(it->a, it->m, &it->c, &it->s);
    } else {
        pde_real c = it->c * it->c1 - it->s * it->s1;
        pde_real s = it->s * it->c1 + it->c * it->s1;
        it->c = c;
        it->s = s;
    }
}

/* The kv-th v-derivative of A cos mv + B sin mv is A*C + B*S. */
static void dv_factors(pde_real c, pde_real s, int m, int kv, pde_real *C, pde_real *S)
{
    pde_real f = PDE_R(1);
    for (int q = 0; q < kv; q++) {
        f *= (pde_real)m;
    }
    switch (kv & 3) {
    case 0: *C = f * c; *S = f * s; break;
    case 1: *C = -f * s; *S = f * c; break;
    case 2: *C = -f * c; *S = -f * s; break;
    default: *C = f * s; *S = -f * c; break;
    }
}

/* ---- evaluation ----------------------------------------------------------------------- */

/* What does not depend on u at one v: the main modes' cos/sin and the remainder
 * functions r_i and their v-derivatives up to kvmax. */
typedef struct column {
    int kvmax;
    pde_real c[PDE_BW_MAX_N + 1], s[PDE_BW_MAX_N + 1];
    pde_real r[5][4][3];
} column;

static void column_init(const pde_bw_patch *p, const angle *a, int kvmax, column *col)
{
    col->kvmax = kvmax;
    trig_iter it;
    trig_start(&it, a, 0);
    for (int n = 0; n <= p->N; n++) {
        col->c[n] = it.c;
        col->s[n] = it.s;
        trig_next(&it);
    }
    for (int kv = 0; kv <= kvmax; kv++) {
        for (int i = 0; i < 4; i++) {
            for (int c = 0; c < 3; c++) {
                col->r[kv][i][c] = PDE_R(0);
            }
        }
    }
    if (p->rem == NULL || p->rem_modes <= 0) {
        return;
    }
    /* it now stands at mode N + 1 */
    for (int q = 0; q < p->rem_modes; q++, trig_next(&it)) {
        const pde_real *rc = p->rem + (size_t)q * 24u;
        const int m = p->N + 1 + q;
        for (int kv = 0; kv <= kvmax; kv++) {
            pde_real C, S;
            dv_factors(it.c, it.s, m, kv, &C, &S);
            for (int i = 0; i < 4; i++) {
                for (int c = 0; c < 3; c++) {
                    col->r[kv][i][c] += rc[i * 6 + c] * C + rc[i * 6 + 3 + c] * S;
                }
            }
        }
    }
}

/* The basis of modes 0, 1, ... of a patch at one u (the remainder's rate, mode N + 1,
 * last when it has one), derivatives up to kumax: the exponentials of successive modes
 * by products. */
typedef struct basis_iter {
    pde_real a, u, ea, eb, e1, e2;
    int n, last, kumax;
} basis_iter;

static void basis_start(basis_iter *it, const pde_bw_patch *p, pde_real u, int kumax)
{
    it->a = p->a;
    it->u = u;
    it->ea = pde_exp(p->a * (u - PDE_R(1)));
    it->eb = pde_exp(-p->a * u);
    it->e1 = it->e2 = PDE_R(1);
    it->n = 0;
    it->last = (p->rem != NULL && p->rem_modes > 0) ? p->N + 1 : p->N;
    it->kumax = kumax;
}

static void basis_next(basis_iter *it, pde_real phi[5][4])
{
    const pde_real al = it->a * (pde_real)it->n;
    if (al < PDE_BW_SMALL_AN) {
        basis_small(al, it->u, it->kumax, phi);
    } else {
        basis_exp(al, it->u, it->e1, it->e2, it->kumax, phi);
    }
    it->e1 *= it->ea;
    it->e2 *= it->eb;
    it->n++;
}

/* out[ku][kv][c] for ku <= kumax, kv <= col->kvmax. */
static void eval_col(const pde_bw_patch *p, const column *col, pde_real u, int kumax,
                     pde_real out[5][5][3])
{
    const int kvmax = col->kvmax;
    for (int ku = 0; ku <= kumax; ku++) {
        for (int kv = 0; kv <= kvmax; kv++) {
            for (int c = 0; c < 3; c++) {
                out[ku][kv][c] = PDE_R(0);
            }
        }
    }
    basis_iter it;
    basis_start(&it, p, u, kumax);
    for (int n = 0; n <= it.last; n++) {
        pde_real phi[5][4];
        basis_next(&it, phi);
        for (int kv = 0; kv <= kvmax; kv++) {
            pde_real vec[4][3];
            if (n <= p->N) {
                if (n == 0 && kv > 0) {
                    continue;
                }
                pde_real C, S;
                dv_factors(col->c[n], col->s[n], n, kv, &C, &S);
                for (int i = 0; i < 4; i++) {
                    for (int c = 0; c < 3; c++) {
                        vec[i][c] = p->coef[n][i][c] * C + p->coef[n][4 + i][c] * S;
                    }
                }
            } else {
                for (int i = 0; i < 4; i++) {
                    for (int c = 0; c < 3; c++) {
                        vec[i][c] = col->r[kv][i][c];
                    }
                }
            }
            for (int ku = 0; ku <= kumax; ku++) {
                for (int c = 0; c < 3; c++) {
                    out[ku][kv][c] += phi[ku][0] * vec[0][c] + phi[ku][1] * vec[1][c] +
                                      phi[ku][2] * vec[2][c] + phi[ku][3] * vec[3][c];
                }
            }
        }
    }
}

/* What depends on u alone, for evaluations at many v with the same u: for every main
 * mode n, t[n][ku] = (A, B), the ku-th u-derivative (ku <= 1) of its cosine part
 * sum_i phi_i coef[n][i] and of its sine part sum_i phi_i coef[n][4+i]; phr the basis of
 * the remainder's rate (mode N + 1) and its u-derivative. */
typedef struct uterms {
    int kumax;
    pde_real t[PDE_BW_MAX_N + 1][2][2][3];
    pde_real phr[2][4];
} uterms;

static void uterms_at(const pde_bw_patch *p, pde_real u, int kumax, uterms *ut)
{
    ut->kumax = kumax;
    basis_iter it;
    basis_start(&it, p, u, kumax);
    for (int n = 0; n <= it.last; n++) {
        pde_real phi[5][4];
        basis_next(&it, phi);
        if (n > p->N) {
            for (int ku = 0; ku <= kumax; ku++) {
                for (int i = 0; i < 4; i++) {
                    ut->phr[ku][i] = phi[ku][i];
                }
            }
            continue;
        }
        for (int ku = 0; ku <= kumax; ku++) {
            for (int h = 0; h < 2; h++) {
                for (int c = 0; c < 3; c++) {
                    ut->t[n][ku][h][c] = phi[ku][0] * p->coef[n][4 * h][c] +
                                         phi[ku][1] * p->coef[n][4 * h + 1][c] +
                                         phi[ku][2] * p->coef[n][4 * h + 2][c] +
                                         phi[ku][3] * p->coef[n][4 * h + 3][c];
                }
            }
        }
    }
}

/* X at the column's v from the u terms; with ut->kumax = 1 (and col->kvmax >= 1) also
 * X_u and X_v (Xu, Xv may be NULL otherwise). */
static void uterms_eval(const pde_bw_patch *p, const uterms *ut, const column *col,
                        pde_real X[3], pde_real Xu[3], pde_real Xv[3])
{
    const bool d1 = ut->kumax >= 1;
    for (int c = 0; c < 3; c++) {
        X[c] = ut->t[0][0][0][c];
        if (d1) {
            Xu[c] = ut->t[0][1][0][c];
            Xv[c] = PDE_R(0);
        }
    }
    for (int n = 1; n <= p->N; n++) {
        const pde_real cn = col->c[n], sn = col->s[n], nn = (pde_real)n;
        for (int c = 0; c < 3; c++) {
            const pde_real A = ut->t[n][0][0][c], B = ut->t[n][0][1][c];
            X[c] += A * cn + B * sn;
            if (d1) {
                Xu[c] += ut->t[n][1][0][c] * cn + ut->t[n][1][1][c] * sn;
                Xv[c] += nn * (B * cn - A * sn);
            }
        }
    }
    if (p->rem == NULL || p->rem_modes <= 0) {
        return;
    }
    for (int c = 0; c < 3; c++) {
        for (int i = 0; i < 4; i++) {
            X[c] += ut->phr[0][i] * col->r[0][i][c];
            if (d1) {
                Xu[c] += ut->phr[1][i] * col->r[0][i][c];
                Xv[c] += ut->phr[0][i] * col->r[1][i][c];
            }
        }
    }
}

static void cross3(const pde_real a[3], const pde_real b[3], pde_real c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static pde_real norm3(const pde_real a[3])
{
    return pde_hypot(pde_hypot(a[0], a[1]), a[2]);
}

/* The unit normal at u from X_u, X_v, X_uv; the limit at a collapsed end. */
static int normal_at(const pde_bw_patch *p, pde_real u, const pde_real Xu[3],
                     const pde_real Xv[3], const pde_real Xuv[3], pde_real nrm[3])
{
    pde_real c[3];
    pde_real len;
    const bool at0 = u == PDE_R(0) && (p->flags & PDE_BW_COLLAPSED_U0);
    const bool at1 = u == PDE_R(1) && (p->flags & PDE_BW_COLLAPSED_U1);
    if (at0 || at1) {
        cross3(Xu, Xuv, c);
        if (at1) {
            c[0] = -c[0];
            c[1] = -c[1];
            c[2] = -c[2];
        }
        len = norm3(c);
        if (!(len > PDE_R(16) * PDE_REAL_EPS * norm3(Xu) * norm3(Xuv))) {
            len = PDE_R(0);
        }
    } else {
        cross3(Xu, Xv, c);
        len = norm3(c);
        if (!(len > PDE_R(16) * PDE_REAL_EPS * norm3(Xu) * norm3(Xv))) {
            len = PDE_R(0);
        }
    }
    if (!(len > PDE_R(0)) || !pde_isfinite(len)) {
        nrm[0] = nrm[1] = nrm[2] = PDE_R(0);
        return PDE_EDEGEN;
    }
    for (int k = 0; k < 3; k++) {
        nrm[k] = c[k] / len;
    }
    return 0;
}

static bool patch_ok(const pde_bw_patch *p)
{
    return p != NULL && p->N >= 1 && p->N <= PDE_BW_MAX_N && p->a > PDE_R(0) &&
           p->rem_modes >= 0 && p->rem_modes <= PDE_BW_MAX_M / 2;
}

static int eval_angle(const pde_bw_patch *p, pde_real u, const angle *a, pde_bw_point *out)
{
    if (!patch_ok(p) || out == NULL) {
        return PDE_EINVAL;
    }
    if (!pde_isfinite(u) || !pde_isfinite(a->v)) {
        return PDE_EDOM;
    }
    if (!(u >= PDE_R(0) && u <= PDE_R(1))) {
        return PDE_EINVAL;
    }
    column col;
    pde_real d[5][5][3];
    column_init(p, a, 2, &col);
    eval_col(p, &col, u, 2, d);
    for (int c = 0; c < 3; c++) {
        out->X[c] = d[0][0][c];
        out->Xu[c] = d[1][0][c];
        out->Xv[c] = d[0][1][c];
        out->Xuu[c] = d[2][0][c];
        out->Xuv[c] = d[1][1][c];
        out->Xvv[c] = d[0][2][c];
    }
    return normal_at(p, u, out->Xu, out->Xv, out->Xuv, out->normal);
}

int pde_bw_eval(const pde_bw_patch *patch, pde_real u, pde_real v, pde_bw_point *out)
{
    const angle a = {v, 0, 0};
    return eval_angle(patch, u, &a, out);
}

int pde_bw_eval_grid(const pde_bw_patch *patch, pde_real u, int j, int nv,
                     pde_bw_point *out)
{
    if (nv < 1) {
        return PDE_EINVAL;
    }
    const angle a = {PDE_R(0), j, nv};
    return eval_angle(patch, u, &a, out);
}

int pde_bw_eval_ring(const pde_bw_patch *patch, pde_real u, int nv, pde_real *xyz,
                     int stride)
{
    if (!patch_ok(patch) || xyz == NULL || nv < 1 || stride < 3) {
        return PDE_EINVAL;
    }
    if (!pde_isfinite(u)) {
        return PDE_EDOM;
    }
    if (!(u >= PDE_R(0) && u <= PDE_R(1))) {
        return PDE_EINVAL;
    }
    uterms ut;
    uterms_at(patch, u, 0, &ut);
    for (int j = 0; j < nv; j++) {
        const angle a = {PDE_R(0), j, nv};
        column col;
        column_init(patch, &a, 0, &col);
        uterms_eval(patch, &ut, &col, xyz + (size_t)j * (size_t)stride, NULL, NULL);
    }
    return 0;
}

int pde_bw_eval_deriv(const pde_bw_patch *patch, pde_real u, pde_real v, int ku, int kv,
                      pde_real out[3])
{
    if (!patch_ok(patch) || out == NULL || ku < 0 || ku > 4 || kv < 0 || kv > 4) {
        return PDE_EINVAL;
    }
    if (!pde_isfinite(u) || !pde_isfinite(v)) {
        return PDE_EDOM;
    }
    if (!(u >= PDE_R(0) && u <= PDE_R(1))) {
        return PDE_EINVAL;
    }
    const angle a = {v, 0, 0};
    column col;
    pde_real d[5][5][3];
    column_init(patch, &a, kv, &col);
    eval_col(patch, &col, u, ku, d);
    for (int c = 0; c < 3; c++) {
        out[c] = d[ku][kv][c];
    }
    return 0;
}

/* ---- quadrature ------------------------------------------------------------------------- */

typedef struct quad_acc {
    pde_real area, vol, varea[3], cvol[3], carea[3];
} quad_acc;

static int highest_mode(const pde_bw_patch *p)
{
    return p->N + ((p->rem != NULL) ? p->rem_modes : 0);
}

/* Adds one patch's integrals (orientation sign, reference point ref) to acc. The
 * u-dependent terms are evaluated once per Gauss point (the basis is the costly part),
 * then every column of the trapezoid rule in v combines them. */
static void integrate_patch(const pde_bw_patch *p, pde_real sign, const pde_real ref[3],
                            int nq, const pde_real *gx, const pde_real *gw, int nvq,
                            quad_acc *acc)
{
    const pde_real hv = PDE_TWO_PI / (pde_real)nvq;
    for (int q = 0; q < nq; q++) {
        uterms ut;
        uterms_at(p, gx[q], 1, &ut);
        quad_acc rowacc = {PDE_R(0), PDE_R(0), {0}, {0}, {0}};
        for (int j = 0; j < nvq; j++) {
            const angle a = {PDE_R(0), j, nvq};
            column col;
            column_init(p, &a, 1, &col);
            pde_real X[3], Xu[3], Xv[3], n[3], x[3];
            uterms_eval(p, &ut, &col, X, Xu, Xv);
            cross3(Xu, Xv, n);
            const pde_real dA = norm3(n);
            rowacc.area += dA;
            pde_real dot = PDE_R(0);
            for (int c = 0; c < 3; c++) {
                x[c] = X[c] - ref[c];
                dot += x[c] * n[c];
                rowacc.varea[c] += n[c];
                rowacc.cvol[c] += PDE_R(0.5) * x[c] * x[c] * n[c];
                rowacc.carea[c] += x[c] * dA;
            }
            rowacc.vol += dot;
        }
        const pde_real w = gw[q] * hv;
        acc->area += rowacc.area * w;
        acc->vol += sign * rowacc.vol * w / PDE_R(3);
        for (int c = 0; c < 3; c++) {
            acc->varea[c] += sign * rowacc.varea[c] * w;
            acc->cvol[c] += sign * rowacc.cvol[c] * w;
            acc->carea[c] += rowacc.carea[c] * w;
        }
    }
}

static int quad_sizes(const pde_bw_patch *p, int *nq, int *nvq)
{
    if (*nq == 0) {
        *nq = 32;
    }
    if (*nvq == 0) {
        *nvq = pde_imax(64, 4 * highest_mode(p));
    }
    if (*nq < 1 || *nq > PDE_BW_MAX_QUAD || *nvq < 3 || *nvq > 65536) {
        return PDE_EINVAL;
    }
    return 0;
}

int pde_bw_area(const pde_bw_patch *patch, int nq, int nvq, pde_real *area)
{
    if (!patch_ok(patch) || area == NULL) {
        return PDE_EINVAL;
    }
    int err = quad_sizes(patch, &nq, &nvq);
    if (err) {
        return err;
    }
    pde_real gx[PDE_BW_MAX_QUAD], gw[PDE_BW_MAX_QUAD];
    err = pde_linalg_gauss_legendre(nq, PDE_R(0), PDE_R(1), gx, gw);
    if (err) {
        return err;
    }
    quad_acc acc = {PDE_R(0), PDE_R(0), {0}, {0}, {0}};
    const pde_real ref[3] = {PDE_R(0), PDE_R(0), PDE_R(0)};
    integrate_patch(patch, PDE_R(1), ref, nq, gx, gw, nvq, &acc);
    if (!pde_isfinite(acc.area)) {
        return PDE_EDOM;
    }
    if (!(acc.area > PDE_R(1000) * PDE_REAL_EPS * patch->scale * patch->scale)) {
        return PDE_EDEGEN;
    }
    *area = acc.area;
    return 0;
}

int pde_bw_properties(const pde_bw_patch *const *patches, const int *orient, int count,
                      int nq, int nvq, pde_bw_props *out)
{
    if (patches == NULL || out == NULL || count < 1 || count > 64) {
        return PDE_EINVAL;
    }
    pde_real scale = PDE_R(0);
    for (int i = 0; i < count; i++) {
        if (!patch_ok(patches[i])) {
            return PDE_EINVAL;
        }
        if (orient != NULL && orient[i] != 1 && orient[i] != -1) {
            return PDE_EINVAL;
        }
        int q = nq, qv = nvq;
        int err = quad_sizes(patches[i], &q, &qv);
        if (err) {
            return err;
        }
        scale = pde_fmax(scale, patches[i]->scale);
    }
    pde_real gx[PDE_BW_MAX_QUAD], gw[PDE_BW_MAX_QUAD];
    int cur_nq = 0;
    /* reference point: patch 0's mode-0 value at u = 1/2, inside or near the shape */
    pde_real ref[3];
    for (int c = 0; c < 3; c++) {
        ref[c] = patches[0]->coef[0][0][c];
    }
    quad_acc acc = {PDE_R(0), PDE_R(0), {0}, {0}, {0}};
    for (int i = 0; i < count; i++) {
        int q = nq, qv = nvq;
        (void)quad_sizes(patches[i], &q, &qv);
        if (q != cur_nq) {
            int err = pde_linalg_gauss_legendre(q, PDE_R(0), PDE_R(1), gx, gw);
            if (err) {
                return err;
            }
            cur_nq = q;
        }
        const pde_real sign = (orient != NULL && orient[i] < 0) ? PDE_R(-1) : PDE_R(1);
        integrate_patch(patches[i], sign, ref, q, gx, gw, qv, &acc);
    }
    if (!pde_isfinite(acc.area) || !pde_isfinite(acc.vol)) {
        return PDE_EDOM;
    }
    if (!(acc.area > PDE_R(1000) * PDE_REAL_EPS * scale * scale)) {
        return PDE_EDEGEN;
    }
    pde_bw_props r;
    r.area = acc.area;
    r.volume = acc.vol;
    r.closure = norm3(acc.varea) / acc.area;
    for (int c = 0; c < 3; c++) {
        r.area_centroid[c] = ref[c] + acc.carea[c] / acc.area;
    }
    const pde_real vtiny = PDE_R(1000) * PDE_REAL_EPS * acc.area * pde_sqrt(acc.area);
    if (pde_fabs(acc.vol) > vtiny) {
        for (int c = 0; c < 3; c++) {
            r.centroid[c] = ref[c] + acc.cvol[c] / acc.vol;
        }
    } else {
        for (int c = 0; c < 3; c++) {
            r.centroid[c] = r.area_centroid[c];
        }
    }
    *out = r;
    return 0;
}

/* ---- building patches ----------------------------------------------------------------- */

/* The zero-area check shared by solve and from_coef: a coarse quadrature (4 points in
 * u, 2N+3 in v) is enough to tell a surface from a curve or a point. */
static int check_area(pde_bw_patch *p)
{
    pde_real gx[4], gw[4];
    int err = pde_linalg_gauss_legendre(4, PDE_R(0), PDE_R(1), gx, gw);
    if (err) {
        return err;
    }
    quad_acc acc = {PDE_R(0), PDE_R(0), {0}, {0}, {0}};
    const pde_real ref[3] = {PDE_R(0), PDE_R(0), PDE_R(0)};
    integrate_patch(p, PDE_R(1), ref, 4, gx, gw, 2 * p->N + 3, &acc);
    if (!pde_isfinite(acc.area)) {
        return PDE_EDOM;
    }
    if (!(acc.area > PDE_R(1000) * PDE_REAL_EPS * p->scale * p->scale)) {
        return PDE_EDEGEN;
    }
    return 0;
}

/* The u where the condition set puts its positional curve k, or -1 for a derivative. */
static pde_real curve_u(const pde_bw_plan *plan, int k)
{
    pde_real u;
    int d;
    condition_point(plan->conditions, plan->s, plan->t, k, &u, &d);
    return d ? PDE_R(-1) : u;
}

size_t pde_bw_solve_workspace_size(int M)
{
    if (M < 1 || M > PDE_BW_MAX_M) {
        return 0;
    }
    return pde_align_up(2u * (size_t)M * sizeof(pde_real));
}

size_t pde_bw_remainder_size(int M, int N)
{
    if (M < 1 || M > PDE_BW_MAX_M || N < 1 || N > PDE_BW_MAX_N) {
        return 0;
    }
    int q = M / 2 - N;
    if (q <= 0) {
        return 0;
    }
    return pde_align_up(24u * (size_t)q * sizeof(pde_real));
}

static bool curve_is_point(const pde_bw_curve *cv)
{
    if (cv->count == 1) {
        return true;
    }
    for (int j = 1; j < cv->count; j++) {
        for (int c = 0; c < 3; c++) {
            if (cv->xyz[3 * j + c] != cv->xyz[c]) {
                return false;
            }
        }
    }
    return true;
}

/* Mode m's cosine and sine coefficients of a curve (DFT with twiddles cs, sn of M). */
static void curve_mode(const pde_bw_curve *cv, bool point, int M, const pde_real *cs,
                       const pde_real *sn, int m, pde_real cc[3], pde_real ss[3])
{
    for (int c = 0; c < 3; c++) {
        cc[c] = PDE_R(0);
        ss[c] = PDE_R(0);
    }
    if (point) {
        if (m == 0) {
            for (int c = 0; c < 3; c++) {
                cc[c] = cv->xyz[c];
            }
        }
        return;
    }
    int idx = 0;
    for (int j = 0; j < M; j++) {
        const pde_real *x = cv->xyz + 3 * j;
        const pde_real co = cs[idx], si = sn[idx];
        for (int c = 0; c < 3; c++) {
            cc[c] += x[c] * co;
            ss[c] += x[c] * si;
        }
        idx += m;
        if (idx >= M) {
            idx -= M;
        }
    }
    const bool half = m == 0 || 2 * m == M;
    const pde_real f = (half ? PDE_R(1) : PDE_R(2)) / (pde_real)M;
    for (int c = 0; c < 3; c++) {
        cc[c] *= f;
        ss[c] = 2 * m == M || m == 0 ? PDE_R(0) : ss[c] * f;
    }
}

int pde_bw_solve(const pde_bw_plan *plan, const pde_bw_curve curves[4], unsigned flags,
                 pde_real *rem, size_t rem_bytes, void *work, size_t work_bytes,
                 pde_bw_patch *patch)
{
    if (!plan_ok(plan) || curves == NULL || patch == NULL ||
        (flags & ~PDE_BW_NO_REMAINDER) != 0) {
        return PDE_EINVAL;
    }
    const int N = plan->N;
    int M = 1;
    for (int k = 0; k < 4; k++) {
        if (curves[k].xyz == NULL || curves[k].count < 1) {
            return PDE_EINVAL;
        }
        M = pde_imax(M, curves[k].count);
    }
    for (int k = 0; k < 4; k++) {
        if (curves[k].count != 1 && curves[k].count != M) {
            return PDE_EINVAL;
        }
    }
    if (M > 1 && (M < 2 * N + 1 || M > PDE_BW_MAX_M)) {
        return PDE_EINVAL;
    }
    for (int k = 0; k < 4; k++) {
        for (int j = 0; j < 3 * curves[k].count; j++) {
            if (!pde_isfinite(curves[k].xyz[j])) {
                return PDE_EDOM;
            }
        }
    }
    if (M == 1) {
        return PDE_EDEGEN;      /* four points: no surface */
    }
    const int mmax = M / 2;
    const bool rem_on = !(flags & PDE_BW_NO_REMAINDER) && mmax > N;
    if (work == NULL || work_bytes < pde_bw_solve_workspace_size(M)) {
        return PDE_ENOSPC;
    }
    if (rem_on && (rem == NULL || rem_bytes < pde_bw_remainder_size(M, N))) {
        return PDE_ENOSPC;
    }
    pde_real *cs = (pde_real *)work, *sn = cs + M;
    for (int k = 0; k < M; k++) {
        const int kk = 2 * k <= M ? k : k - M;
        pde_sincos(PDE_TWO_PI * (pde_real)kk / (pde_real)M, &sn[k], &cs[k]);
    }
    bool point[4];
    for (int k = 0; k < 4; k++) {
        point[k] = curve_is_point(&curves[k]);
    }

    pde_memset(patch, 0, sizeof *patch);
    patch->a = plan->a;
    patch->N = N;
    patch->M = M;
    patch->cond = plan->cond_max;
    patch->rem_modes = rem_on ? mmax - N : 0;
    patch->rem = rem_on ? rem : NULL;

    const int last = rem_on ? mmax : N;
    for (int m = 0; m <= last; m++) {
        pde_real rc[4][3], rs[4][3];
        for (int k = 0; k < 4; k++) {
            curve_mode(&curves[k], point[k], M, cs, sn, m, rc[k], rs[k]);
        }
        const pde_real *inv = plan->inv[m <= N ? m : N + 1];
        pde_real xc[4][3], xs[4][3];
        for (int i = 0; i < 4; i++) {
            for (int c = 0; c < 3; c++) {
                xc[i][c] = inv[i * 4] * rc[0][c] + inv[i * 4 + 1] * rc[1][c] +
                           inv[i * 4 + 2] * rc[2][c] + inv[i * 4 + 3] * rc[3][c];
                xs[i][c] = inv[i * 4] * rs[0][c] + inv[i * 4 + 1] * rs[1][c] +
                           inv[i * 4 + 2] * rs[2][c] + inv[i * 4 + 3] * rs[3][c];
            }
        }
        if (m <= N) {
            for (int i = 0; i < 4; i++) {
                for (int c = 0; c < 3; c++) {
                    patch->coef[m][i][c] = xc[i][c];
                    patch->coef[m][4 + i][c] = m == 0 ? PDE_R(0) : xs[i][c];
                }
            }
        } else {
            pde_real *dst = rem + (size_t)(m - N - 1) * 24u;
            for (int i = 0; i < 4; i++) {
                for (int c = 0; c < 3; c++) {
                    dst[i * 6 + c] = xc[i][c];
                    dst[i * 6 + 3 + c] = xs[i][c];
                }
            }
        }
    }

    /* size of the data: positions' bounding box, and the largest tangent */
    pde_real lo[3], hi[3], tmax = PDE_R(0);
    bool first = true;
    for (int k = 0; k < 4; k++) {
        const pde_real uk = curve_u(plan, k);
        for (int j = 0; j < curves[k].count; j++) {
            const pde_real *x = curves[k].xyz + 3 * j;
            if (uk < PDE_R(0)) {
                tmax = pde_fmax(tmax, norm3(x));
                continue;
            }
            for (int c = 0; c < 3; c++) {
                lo[c] = first ? x[c] : pde_fmin(lo[c], x[c]);
                hi[c] = first ? x[c] : pde_fmax(hi[c], x[c]);
            }
            first = false;
        }
        if (uk == PDE_R(0) && point[k]) {
            patch->flags |= PDE_BW_COLLAPSED_U0;
            for (int c = 0; c < 3; c++) {
                patch->end[0][c] = curves[k].xyz[c];
            }
        }
        if (uk == PDE_R(1) && point[k]) {
            patch->flags |= PDE_BW_COLLAPSED_U1;
            for (int c = 0; c < 3; c++) {
                patch->end[1][c] = curves[k].xyz[c];
            }
        }
    }
    const pde_real diag[3] = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
    patch->scale = pde_fmax(norm3(diag), tmax);
    int err = patch->scale > PDE_R(0) && pde_isfinite(patch->scale) ? check_area(patch)
                                                                    : PDE_EDEGEN;
    if (err) {
        pde_memset(patch, 0, sizeof *patch);
        return err;
    }
    return 0;
}

int pde_bw_patch_from_coef(pde_bw_patch *patch, pde_real a, int N, const pde_real *coef)
{
    if (patch == NULL || coef == NULL || N < 1 || N > PDE_BW_MAX_N) {
        return PDE_EINVAL;
    }
    if (!pde_isfinite(a)) {
        return PDE_EDOM;
    }
    if (!(a > PDE_R(0)) || !(a * (pde_real)(N + 1) <= PDE_R(1000))) {
        return PDE_EINVAL;
    }
    for (int i = 0; i < (N + 1) * 24; i++) {
        if (!pde_isfinite(coef[i])) {
            return PDE_EDOM;
        }
    }
    pde_bw_patch p;
    pde_memset(&p, 0, sizeof p);
    p.a = a;
    p.N = N;
    for (int n = 0; n <= N; n++) {
        for (int r = 0; r < 8; r++) {
            for (int c = 0; c < 3; c++) {
                p.coef[n][r][c] = n == 0 && r >= 4 ? PDE_R(0) : coef[(n * 8 + r) * 3 + c];
            }
        }
    }
    /* size: bounding box of a coarse grid of points */
    pde_real lo[3], hi[3];
    for (int i = 0; i <= 8; i++) {
        uterms ut;
        uterms_at(&p, (pde_real)i / PDE_R(8), 0, &ut);
        for (int j = 0; j < 16; j++) {
            const angle ang = {PDE_R(0), j, 16};
            column col;
            pde_real X[3];
            column_init(&p, &ang, 0, &col);
            uterms_eval(&p, &ut, &col, X, NULL, NULL);
            for (int c = 0; c < 3; c++) {
                lo[c] = (i | j) == 0 ? X[c] : pde_fmin(lo[c], X[c]);
                hi[c] = (i | j) == 0 ? X[c] : pde_fmax(hi[c], X[c]);
            }
        }
    }
    const pde_real diag[3] = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
    p.scale = norm3(diag);
    if (!(p.scale > PDE_R(0)) || !pde_isfinite(p.scale)) {
        return PDE_EDEGEN;
    }
    /* collapsed ends: every mode n >= 1 vanishes there */
    for (int e = 0; e < 2; e++) {
        const pde_real u = e == 0 ? PDE_R(0) : PDE_R(1);
        pde_real worst = PDE_R(0), x0[3] = {0, 0, 0};
        for (int n = 0; n <= N; n++) {
            pde_real phi[5][4];
            basis_any(a * (pde_real)n, u, 0, phi);
            for (int half = 0; half < 2; half++) {
                pde_real v[3];
                for (int c = 0; c < 3; c++) {
                    v[c] = PDE_R(0);
                    for (int i = 0; i < 4; i++) {
                        v[c] += phi[0][i] * p.coef[n][half * 4 + i][c];
                    }
                    if (n == 0 && half == 0) {
                        x0[c] = v[c];
                    }
                }
                if (n > 0) {
                    worst = pde_fmax(worst, norm3(v));
                }
            }
        }
        if (worst <= PDE_R(1000) * PDE_REAL_EPS * p.scale) {
            p.flags |= e == 0 ? PDE_BW_COLLAPSED_U0 : PDE_BW_COLLAPSED_U1;
            for (int c = 0; c < 3; c++) {
                p.end[e][c] = x0[c];
            }
        }
    }
    int err = check_area(&p);
    if (err) {
        return err;
    }
    *patch = p;
    return 0;
}

/* ---- tessellation ------------------------------------------------------------------- */

static bool row_collapsed(const pde_bw_patch *p, int i, int nu)
{
    return (i == 0 && (p->flags & PDE_BW_COLLAPSED_U0)) ||
           (i == nu - 1 && (p->flags & PDE_BW_COLLAPSED_U1));
}

int pde_bw_mesh_size(const pde_bw_patch *patch, int nu, int nv, int *nvert, int *ntri)
{
    if (!patch_ok(patch) || nvert == NULL || ntri == NULL || nu < 2 || nv < 3 ||
        nu > 65536 || nv > 65536 || (long long)nu * nv > (1LL << 28)) {
        return PDE_EINVAL;
    }
    int nvtx = 0, nt = 0;
    for (int i = 0; i < nu; i++) {
        nvtx += row_collapsed(patch, i, nu) ? 1 : nv;
        if (i + 1 < nu) {
            const bool a = row_collapsed(patch, i, nu), b = row_collapsed(patch, i + 1, nu);
            nt += a && b ? 0 : (a || b) ? nv : 2 * nv;
        }
    }
    *nvert = nvtx;
    *ntri = nt;
    return 0;
}

int pde_bw_tessellate(const pde_bw_patch *patch, int nu, int nv, pde_real *xyz,
                      pde_real *normals, int vert_cap, int32_t *tri, int tri_cap,
                      int *nvert, int *ntri)
{
    int nvtx, nt;
    int err = pde_bw_mesh_size(patch, nu, nv, &nvtx, &nt);
    if (err) {
        return err;
    }
    if (xyz == NULL || tri == NULL || nvert == NULL || ntri == NULL) {
        return PDE_EINVAL;
    }
    if (vert_cap < nvtx || tri_cap < nt) {
        return PDE_ENOSPC;
    }
    /* first vertex of each row */
    const bool c0 = row_collapsed(patch, 0, nu), c1 = row_collapsed(patch, nu - 1, nu);
#define ROW_START(i) ((i) == 0 ? 0 : (c0 ? 1 : nv) + ((i) - 1) * nv)
#define VTX(i, j) (row_collapsed(patch, (i), nu) ? ROW_START(i) : ROW_START(i) + ((j) % nv))
    pde_real nsum[2][3] = {{0, 0, 0}, {0, 0, 0}};
    for (int j = 0; j < nv; j++) {
        const angle a = {PDE_R(0), j, nv};
        column col;
        column_init(patch, &a, 1, &col);
        for (int i = 0; i < nu; i++) {
            const pde_real u = i == nu - 1 ? PDE_R(1) : (pde_real)i / (pde_real)(nu - 1);
            pde_real d[5][5][3], nrm[3];
            eval_col(patch, &col, u, 1, d);
            (void)normal_at(patch, u, d[1][0], d[0][1], d[1][1], nrm);
            const bool col_row = row_collapsed(patch, i, nu);
            if (col_row) {
                const int e = i == 0 ? 0 : 1;
                for (int c = 0; c < 3; c++) {
                    nsum[e][c] += nrm[c];
                }
                if (j == 0) {
                    for (int c = 0; c < 3; c++) {
                        xyz[3 * ROW_START(i) + c] = patch->end[e][c];
                    }
                }
                continue;
            }
            const int vi = VTX(i, j);
            for (int c = 0; c < 3; c++) {
                xyz[3 * vi + c] = d[0][0][c];
                if (normals != NULL) {
                    normals[3 * vi + c] = nrm[c];
                }
            }
        }
    }
    if (normals != NULL) {
        for (int e = 0; e < 2; e++) {
            if (!(e == 0 ? c0 : c1)) {
                continue;
            }
            pde_real len = norm3(nsum[e]);
            const int vi = e == 0 ? 0 : ROW_START(nu - 1);
            for (int c = 0; c < 3; c++) {
                normals[3 * vi + c] = len > PDE_R(0) ? nsum[e][c] / len : PDE_R(0);
            }
        }
    }
    int t = 0;
    for (int i = 0; i + 1 < nu; i++) {
        const bool a = row_collapsed(patch, i, nu), b = row_collapsed(patch, i + 1, nu);
        if (a && b) {
            continue;
        }
        for (int j = 0; j < nv; j++) {
            const int32_t p00 = VTX(i, j), p01 = VTX(i, j + 1);
            const int32_t p10 = VTX(i + 1, j), p11 = VTX(i + 1, j + 1);
            if (a) {
                tri[3 * t] = p00; tri[3 * t + 1] = p10; tri[3 * t + 2] = p11; t++;
            } else if (b) {
                tri[3 * t] = p00; tri[3 * t + 1] = p10; tri[3 * t + 2] = p01; t++;
            } else {
                tri[3 * t] = p00; tri[3 * t + 1] = p10; tri[3 * t + 2] = p11; t++;
                tri[3 * t] = p00; tri[3 * t + 1] = p11; tri[3 * t + 2] = p01; t++;
            }
        }
    }
#undef VTX
#undef ROW_START
    *nvert = nvtx;
    *ntri = t;
    return 0;
}
