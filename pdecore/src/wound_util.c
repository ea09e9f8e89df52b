/*
 * Small dense algebra for pdecore/wound: a symmetric 3x3 eigensolver (planes of point
 * sets) and a Cholesky solve (the skin's least-squares polynomial).
 */
#include "wound_internal.h"

void pde_wound__sym3_eig(const pde_real a[9], pde_real w[3], pde_real v[9])
{
    pde_real m[9];
    for (int k = 0; k < 9; k++) {
        m[k] = a[k];
        v[k] = (k % 4 == 0) ? PDE_R(1) : PDE_R(0);
    }
    for (int sweep = 0; sweep < 32; sweep++) {
        pde_real off = pde_fabs(m[1]) + pde_fabs(m[2]) + pde_fabs(m[5]);
        pde_real diag = pde_fabs(m[0]) + pde_fabs(m[4]) + pde_fabs(m[8]);
        if (!(off > PDE_REAL_EPS * PDE_R(1e-3) * diag) || off == PDE_R(0)) {
            break;
        }
        static const int P[3] = {0, 0, 1}, Q[3] = {1, 2, 2};
        for (int r = 0; r < 3; r++) {
            int p = P[r], q = Q[r];
            pde_real apq = m[3 * p + q];
            if (apq == PDE_R(0)) {
                continue;
            }
            pde_real theta = (m[3 * q + q] - m[3 * p + p]) / (PDE_R(2) * apq);
            pde_real t = (theta >= PDE_R(0) ? PDE_R(1) : -PDE_R(1)) /
                         (pde_fabs(theta) + pde_sqrt(theta * theta + PDE_R(1)));
            pde_real c = PDE_R(1) / pde_sqrt(t * t + PDE_R(1)), s = t * c;
            for (int k = 0; k < 3; k++) {
                /* columns p, q of m */
                pde_real mkp = m[3 * k + p], mkq = m[3 * k + q];
                m[3 * k + p] = c * mkp - s * mkq;
                m[3 * k + q] = s * mkp + c * mkq;
            }
            for (int k = 0; k < 3; k++) {
                /* rows p, q of m */
                pde_real mpk = m[3 * p + k], mqk = m[3 * q + k];
                m[3 * p + k] = c * mpk - s * mqk;
                m[3 * q + k] = s * mpk + c * mqk;
            }
            for (int k = 0; k < 3; k++) {
                pde_real vkp = v[3 * k + p], vkq = v[3 * k + q];
                v[3 * k + p] = c * vkp - s * vkq;
                v[3 * k + q] = s * vkp + c * vkq;
            }
        }
    }
    w[0] = m[0];
    w[1] = m[4];
    w[2] = m[8];
    /* ascending order, columns of v alongside */
    for (int i = 0; i < 2; i++) {
        for (int j = 0; j < 2 - i; j++) {
            if (w[j] > w[j + 1]) {
                pde_real t = w[j];
                w[j] = w[j + 1];
                w[j + 1] = t;
                for (int k = 0; k < 3; k++) {
                    pde_real u = v[3 * k + j];
                    v[3 * k + j] = v[3 * k + j + 1];
                    v[3 * k + j + 1] = u;
                }
            }
        }
    }
}

int pde_wound__cholesky_solve(pde_real *a, pde_real *b, int n)
{
    for (int j = 0; j < n; j++) {
        pde_real d = a[j * n + j];
        for (int k = 0; k < j; k++) {
            d -= a[j * n + k] * a[j * n + k];
        }
        if (!(d > PDE_R(0))) {
            return PDE_ESINGULAR;
        }
        d = pde_sqrt(d);
        a[j * n + j] = d;
        for (int i = j + 1; i < n; i++) {
            pde_real s = a[i * n + j];
            for (int k = 0; k < j; k++) {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for (int i = 0; i < n; i++) {
        pde_real s = b[i];
        for (int k = 0; k < i; k++) {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for (int i = n - 1; i >= 0; i--) {
        pde_real s = b[i];
        for (int k = i + 1; k < n; k++) {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    return 0;
}
