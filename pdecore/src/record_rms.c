/*
 * The record's check (pdecore/record.h): the bed rebuilt from an encoded record against
 * the measured bed, in caller memory.
 */
#include "pdecore/model.h"
#include "pdecore/record.h"

/* The layout: the coefficients, then the patch, then pde_model_rms's workspace for the
 * most modes the coefficients can hold (the header gives their count, not the modes). */
static bool layout(const uint8_t *buf, size_t len, pde_record *rec, size_t *ncoef, size_t *bytes)
{
    *ncoef = 0;
    if (pde_record_decode(buf, len, rec, NULL, 0, ncoef) != PDE_ENOSPC || *ncoef == 0) {
        return false;
    }
    int N = 1;
    while (N < PDE_BW_MAX_N && (size_t)PDE_MODEL_COEFS(N + 1) <= *ncoef) {
        N++;
    }
    size_t rms = pde_model_rms_workspace_size(N);
    if (rms == 0) {
        return false;
    }
    *bytes = pde_align_up(*ncoef * sizeof(pde_real)) + pde_align_up(sizeof(pde_bw_patch)) + rms;
    return true;
}

size_t pde_record_bed_rms_workspace_size(const uint8_t *buf, size_t len)
{
    pde_record rec;
    size_t ncoef, bytes;
    return buf != NULL && layout(buf, len, &rec, &ncoef, &bytes) ? bytes : 0;
}

int pde_record_bed_rms(const uint8_t *buf, size_t len, const struct pde_model_cloud *cloud,
                       int max_points, void *work, size_t work_bytes,
                       struct pde_model_rms_info *out)
{
    pde_record rec;
    size_t ncoef, bytes;
    if (buf == NULL || cloud == NULL || out == NULL) {
        return PDE_EINVAL;
    }
    if (!layout(buf, len, &rec, &ncoef, &bytes)) {
        size_t need = 0;
        int rc = pde_record_decode(buf, len, &rec, NULL, 0, &need);
        return rc != 0 && rc != PDE_ENOSPC ? rc : PDE_EEMPTY;
    }
    if (work == NULL || work_bytes < bytes) {
        return PDE_ENOSPC;
    }
    pde_real *coef = (pde_real *)work;
    pde_bw_patch *bed = (pde_bw_patch *)(void *)((uint8_t *)work + pde_align_up(ncoef * sizeof(pde_real)));
    void *rws = (uint8_t *)bed + pde_align_up(sizeof(pde_bw_patch));
    size_t rbytes = work_bytes - (size_t)((uint8_t *)rws - (uint8_t *)work);
    size_t got = 0;
    int rc = pde_record_decode(buf, len, &rec, coef, ncoef, &got);
    if (rc) {
        return rc;
    }
    if (rec.n_patches < 1) {
        return PDE_EEMPTY;
    }
    rc = pde_model_patch_import(bed, rec.patch[0].a, rec.patch[0].n_modes, rec.patch[0].coef);
    if (rc) {
        return rc;
    }
    return pde_model_rms(bed, cloud, max_points, rws, rbytes, out);
}
