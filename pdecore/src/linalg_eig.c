/*
 * The symmetric 3x3 eigensolver of pdecore/linalg (cyclic Jacobi): the planes of point
 * sets (the margin's least-squares plane, the automatic margin's skin plane, the
 * simulator's truth).
 */
#include "pdecore/linalg.h"
#include "pdecore/pdmath.h"

void pde_linalg_sym3_eig(const pde_real a[9], pde_real w[3], pde_real v[9])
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
