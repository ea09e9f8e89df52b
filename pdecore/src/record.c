/*
 * The stored visit: encoding, checking and decoding the compact binary of
 * pdecore/record.h (layout and guarantees there), and its CRC-32.
 */
#include <float.h>
#include "pdecore/record.h"
#include "pdecore/pdmath.h"

#define HEADER_BYTES 40u
#define PATCH_HEADER_BYTES 16u
static const uint8_t MAGIC[4] = {'W', 'S', 'R', 'C'};

/* ---- CRC-32, a nibble at a time (a 16-entry table) ---------------------------------- */

static const uint32_t CRC_NIBBLE[16] = {
    0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u,
    0x4DB26158u, 0x5005713Cu, 0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu,
    0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu};

uint32_t pde_record_crc32(uint32_t crc, const uint8_t *p, size_t n)
{
    crc = ~crc;
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        crc = (crc >> 4) ^ CRC_NIBBLE[crc & 15u];
        crc = (crc >> 4) ^ CRC_NIBBLE[crc & 15u];
    }
    return ~crc;
}

/* ---- little-endian fields --------------------------------------------------------------- */

static void put_u16(uint8_t *b, uint32_t v)
{
    b[0] = (uint8_t)(v & 0xFFu);
    b[1] = (uint8_t)((v >> 8) & 0xFFu);
}

static void put_u32(uint8_t *b, uint32_t v)
{
    for (int k = 0; k < 4; k++) {
        b[k] = (uint8_t)((v >> (8 * k)) & 0xFFu);
    }
}

static uint32_t get_u16(const uint8_t *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8);
}

static uint32_t get_u32(const uint8_t *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}

static void put_f32(uint8_t *b, float f)
{
    uint32_t u;
    pde_memcpy(&u, &f, sizeof(u));
    put_u32(b, u);
}

static float get_f32(const uint8_t *b)
{
    uint32_t u = get_u32(b);
    float f;
    pde_memcpy(&f, &u, sizeof(f));
    return f;
}

static bool f32_ok(float f)
{
    return pde_isfinite((pde_real)f);
}

/* pde_real to float32, refusing what float32 cannot hold */
static int to_f32(pde_real x, float *f)
{
    if (!pde_isfinite(x)) {
        return PDE_EDOM;
    }
    if (pde_fabs(x) > (pde_real)FLT_MAX) {
        return PDE_ERANGE;
    }
    *f = (float)x;
    return 0;
}

static int popcount32(uint32_t v)
{
    int n = 0;
    for (; v != 0u; v &= v - 1u) {
        n++;
    }
    return n;
}

/* ---- bit packing -------------------------------------------------------------------------- */

typedef struct bits {
    uint8_t *w;          /* writing (NULL: only counting) */
    const uint8_t *r;    /* reading */
    size_t pos;          /* bit position */
} bits;

static void bits_put(bits *b, uint32_t v, int width)
{
    for (int k = 0; k < width; k++) {
        if (b->w != NULL) {
            size_t byte = b->pos >> 3;
            uint8_t m = (uint8_t)(1u << (b->pos & 7u));
            if ((v >> k) & 1u) {
                b->w[byte] = (uint8_t)(b->w[byte] | m);
            } else {
                b->w[byte] = (uint8_t)(b->w[byte] & (uint8_t)~m);
            }
        }
        b->pos++;
    }
}

static int32_t bits_get(bits *b, int width)
{
    uint32_t v = 0;
    for (int k = 0; k < width; k++) {
        unsigned byte = b->r[b->pos >> 3], sh = (unsigned)(b->pos & 7u);
        if ((byte >> sh) & 1u) {
            v |= 1u << k;
        }
        b->pos++;
    }
    if (width > 0 && ((v >> (width - 1)) & 1u)) {
        return (int32_t)v - (int32_t)(1u << width);
    }
    return (int32_t)v;
}

static int width_of(int32_t v)
{
    int w = 0;
    if (v != 0) {
        w = 1;
        while (!(v >= -(1 << (w - 1)) && v <= (1 << (w - 1)) - 1)) {
            w++;
        }
    }
    return w;
}

/* values in mode block b of a patch, and the offset of its first */
static int block_len(int b)
{
    return b == 0 ? 12 : 24;
}

static int block_off(int b)
{
    return b == 0 ? 0 : 12 + 24 * (b - 1);
}

/* ---- encoding ------------------------------------------------------------------------------ */

/* the origin is subtracted from this coefficient value */
static bool is_position(const pde_record_patch *p, int idx)
{
    return idx < 12 && ((p->origin_mask >> (idx / 3)) & 1u);
}

typedef struct quant {
    float q32, o32[3];
    pde_real q, o[3];
} quant;

/* the value a stored integer k stands for (decoding and encoding alike) */
static pde_real dequantise(const quant *Q, int32_t k, bool position, int d)
{
    pde_real v = (pde_real)k * Q->q;
    return position ? v + Q->o[d] : v;
}

/* what the decoder accepts of a stored integer, so exactly what the encoder writes */
static bool stored_ok(const quant *Q, int32_t k, bool position, int d)
{
    pde_real v = dequantise(Q, k, position, d);
    return k >= -32767 && k <= 32767 && pde_isfinite(v) &&
           pde_fabs(v) <= PDE_R(PDE_RECORD_MAX_ABS_MM);
}

/* the step and origin the decoder accepts (the encoder chooses only these) */
static bool quant_ok(const quant *Q)
{
    for (int d = 0; d < 3; d++) {
        if (!f32_ok(Q->o32[d]) || pde_fabs(Q->o[d]) > PDE_R(PDE_RECORD_MAX_ABS_MM)) {
            return false;
        }
    }
    return f32_ok(Q->q32) && Q->q32 >= (float)PDE_RECORD_MIN_QUANTUM_MM &&
           Q->q32 <= (float)PDE_RECORD_MAX_QUANTUM_MM;
}

static int32_t quantise(const quant *Q, const pde_record_patch *p, int idx)
{
    bool pos = is_position(p, idx);
    pde_real v = p->coef[idx];
    if (pos) {
        v -= Q->o[idx % 3];
    }
    pde_real r = pde_round(v / Q->q);
    r = pde_fmax(-PDE_R(32767), pde_fmin(r, PDE_R(32767)));
    int32_t k = (int32_t)r;
    /* a value within q / 2 of the limit may round beyond it: a step inward (k = 0
     * stands for 0 or the origin, both within the limit) */
    while (k != 0 && !stored_ok(Q, k, pos, idx % 3)) {
        k += k > 0 ? -1 : 1;
    }
    return k;
}

static int check_record(const pde_record *rec)
{
    if (rec->n_patches < 0 || rec->n_patches > PDE_RECORD_MAX_PATCHES ||
        (rec->margin_source != 0 && rec->margin_source != 1) ||
        (rec->from_template != 0 && rec->from_template != 1) ||
        (rec->present >> PDE_REC_NKEYS) != 0u) {
        return PDE_EINVAL;
    }
    for (int k = 0; k < rec->n_patches; k++) {
        const pde_record_patch *p = &rec->patch[k];
        if (p->n_modes < 0 || p->n_modes > PDE_RECORD_MAX_MODES || p->conditions < 0 ||
            p->conditions > 255 || p->origin_mask > 15u || p->coef == NULL) {
            return PDE_EINVAL;
        }
        if (!pde_isfinite(p->a) || !pde_isfinite(p->s) || !pde_isfinite(p->t)) {
            return PDE_EDOM;
        }
        for (int i = 0; i < PDE_RECORD_PATCH_COEFS(p->n_modes); i++) {
            if (!pde_isfinite(p->coef[i])) {
                return PDE_EDOM;
            }
        }
    }
    for (int k = 0; k < rec->n_patches; k++) {
        const pde_record_patch *p = &rec->patch[k];
        for (int i = 0; i < PDE_RECORD_PATCH_COEFS(p->n_modes); i++) {
            if (pde_fabs(p->coef[i]) > PDE_R(PDE_RECORD_MAX_ABS_MM)) {
                return PDE_ERANGE;
            }
        }
    }
    if (rec->quantum_mm > PDE_R(PDE_RECORD_MAX_QUANTUM_MM)) {
        return PDE_EINVAL;
    }
    for (int k = 0; k < PDE_REC_NKEYS; k++) {
        if (((rec->present >> k) & 1u) && !pde_isfinite(rec->value[k])) {
            return PDE_EDOM;
        }
    }
    return 0;
}

/* the next float32 above a positive finite x (x's bit pattern plus one) */
static float next_up(float x)
{
    uint32_t u;
    pde_memcpy(&u, &x, sizeof(u));
    u++;
    pde_memcpy(&x, &u, sizeof(x));
    return x;
}

/* Coefficients are within PDE_RECORD_MAX_ABS_MM (check_record), so no sum, difference
 * or quotient below overflows, in either precision. */
static int choose_quant(const pde_record *rec, quant *Q)
{
    pde_real sum[3] = {0, 0, 0};
    int cnt = 0;
    for (int k = 0; k < rec->n_patches; k++) {
        const pde_record_patch *p = &rec->patch[k];
        for (int c = 0; c < 4; c++) {
            if ((p->origin_mask >> c) & 1u) {
                for (int d = 0; d < 3; d++) {
                    sum[d] += p->coef[3 * c + d];
                }
                cnt++;
            }
        }
    }
    const pde_real lim = PDE_R(PDE_RECORD_MAX_ABS_MM);
    for (int d = 0; d < 3; d++) {
        pde_real o = cnt > 0 ? sum[d] / (pde_real)cnt : PDE_R(0);
        int err = to_f32(pde_fmax(-lim, pde_fmin(o, lim)), &Q->o32[d]);
        if (err) {
            return err;
        }
        /* (the limit is a float32, so the rounded mean stays within it) */
        Q->o[d] = (pde_real)Q->o32[d];
    }
    pde_real maxabs = PDE_R(0);
    for (int k = 0; k < rec->n_patches; k++) {
        const pde_record_patch *p = &rec->patch[k];
        for (int i = 0; i < PDE_RECORD_PATCH_COEFS(p->n_modes); i++) {
            pde_real v = p->coef[i] - (is_position(p, i) ? Q->o[i % 3] : PDE_R(0));
            maxabs = pde_fmax(maxabs, pde_fabs(v));
        }
    }
    pde_real q = rec->quantum_mm > PDE_R(0) ? rec->quantum_mm : PDE_R(PDE_RECORD_QUANTUM_MM);
    q = pde_fmax(q, PDE_R(PDE_RECORD_MIN_QUANTUM_MM));
    q = pde_fmax(q, maxabs / PDE_R(32767));
    int err = to_f32(q, &Q->q32);
    if (err) {
        return err;
    }
    if (Q->q32 < (float)PDE_RECORD_MIN_QUANTUM_MM) {
        Q->q32 = (float)PDE_RECORD_MIN_QUANTUM_MM;
    }
    /* float32 rounding must not shrink the step below what the largest value needs:
     * one float32 up at a time (a normal step, a few steps at most) */
    while ((pde_real)Q->q32 * PDE_R(32767) < maxabs && Q->q32 <= (float)PDE_RECORD_MAX_QUANTUM_MM) {
        Q->q32 = next_up(Q->q32);
    }
    Q->q = (pde_real)Q->q32;
    return quant_ok(Q) ? 0 : PDE_ERANGE;
}

/* writes (or with buf NULL counts) the whole record; returns its length */
static size_t emit(const pde_record *rec, const quant *Q, uint8_t *buf, const float *vals)
{
    size_t pos = HEADER_BYTES;
    if (buf != NULL) {
        pde_memcpy(buf, MAGIC, 4);
        /* the lowest version that holds the record: 1 unless it is a template */
        buf[4] = rec->from_template ? PDE_RECORD_VERSION : PDE_RECORD_VERSION_1;
        buf[5] = (uint8_t)((rec->margin_source & 1) |
                           (rec->from_template ? PDE_RECORD_FLAG_TEMPLATE : 0u));
        buf[10] = (uint8_t)rec->n_patches;
        buf[11] = 0;
        put_u32(buf + 12, rec->present);
        uint64_t t = (uint64_t)rec->captured_at;
        put_u32(buf + 16, (uint32_t)(t & 0xFFFFFFFFu));
        put_u32(buf + 20, (uint32_t)(t >> 32));
        put_f32(buf + 24, Q->q32);
        for (int d = 0; d < 3; d++) {
            put_f32(buf + 28 + 4 * d, Q->o32[d]);
        }
    }
    for (int k = 0; k < rec->n_patches; k++) {
        const pde_record_patch *p = &rec->patch[k];
        int nb = p->n_modes + 1;
        if (buf != NULL) {
            uint8_t *h = buf + pos;
            h[0] = (uint8_t)p->n_modes;
            h[1] = (uint8_t)p->conditions;
            h[2] = (uint8_t)p->origin_mask;
            h[3] = 0;
            put_f32(h + 4, (float)p->a);
            put_f32(h + 8, (float)p->s);
            put_f32(h + 12, (float)p->t);
        }
        pos += PATCH_HEADER_BYTES;
        size_t wpos = pos;
        pos += (size_t)nb;
        bits b = {buf != NULL ? buf + pos : NULL, NULL, 0};
        for (int blk = 0; blk < nb; blk++) {
            int w = 0;
            for (int i = 0; i < block_len(blk); i++) {
                w = pde_imax(w, width_of(quantise(Q, p, block_off(blk) + i)));
            }
            if (buf != NULL) {
                buf[wpos + (size_t)blk] = (uint8_t)w;
            }
            for (int i = 0; i < block_len(blk); i++) {
                bits_put(&b, (uint32_t)quantise(Q, p, block_off(blk) + i), w);
            }
        }
        /* pad to a byte with zeros */
        while (b.pos & 7u) {
            bits_put(&b, 0u, 1);
        }
        pos += b.pos >> 3;
    }
    for (int k = 0; k < PDE_REC_NKEYS; k++) {
        if ((rec->present >> k) & 1u) {
            if (buf != NULL) {
                put_f32(buf + pos, vals[k]);
            }
            pos += 4;
        }
    }
    size_t total = pos + 4;
    if (buf != NULL) {
        put_u16(buf + 6, (uint32_t)total);
        put_u16(buf + 8, (uint32_t)total ^ 0xFFFFu);
        put_u32(buf + pos, pde_record_crc32(0, buf, pos));
    }
    return total;
}

int pde_record_encode(const pde_record *rec, uint8_t *buf, size_t cap, size_t *len)
{
    if (rec == NULL || len == NULL) {
        return PDE_EINVAL;
    }
    int err = check_record(rec);
    if (err) {
        return err;
    }
    float vals[PDE_REC_NKEYS];
    for (int k = 0; k < PDE_REC_NKEYS; k++) {
        vals[k] = 0.0f;
        if ((rec->present >> k) & 1u) {
            err = to_f32(rec->value[k], &vals[k]);
            if (err) {
                return err;
            }
        }
    }
    for (int k = 0; k < rec->n_patches; k++) {
        float f;
        const pde_record_patch *p = &rec->patch[k];
        if ((err = to_f32(p->a, &f)) != 0 || (err = to_f32(p->s, &f)) != 0 ||
            (err = to_f32(p->t, &f)) != 0) {
            return err;
        }
    }
    quant Q;
    err = choose_quant(rec, &Q);
    if (err) {
        return err;
    }
    size_t total = emit(rec, &Q, NULL, vals);
    *len = total;
    if (total > 0xFFFFu) {
        return PDE_ERANGE;
    }
    if (buf == NULL) {
        return 0;
    }
    if (cap < total) {
        return PDE_ENOSPC;
    }
    (void)emit(rec, &Q, buf, vals);
    return 0;
}

/* ---- decoding ------------------------------------------------------------------------------- */

static int check_header(const uint8_t *buf, size_t avail, size_t *len)
{
    if (avail < HEADER_BYTES + 4u) {
        return PDE_ECORRUPT;
    }
    for (int k = 0; k < 4; k++) {
        if (buf[k] != MAGIC[k]) {
            return PDE_ECORRUPT;
        }
    }
    if (buf[4] != PDE_RECORD_VERSION_1 && buf[4] != PDE_RECORD_VERSION) {
        return PDE_ECORRUPT;
    }
    uint32_t L = get_u16(buf + 6);
    if ((get_u16(buf + 8) ^ 0xFFFFu) != L || L < HEADER_BYTES + 4u) {
        return PDE_ECORRUPT;
    }
    *len = L;
    return 0;
}

int pde_record_peek(const uint8_t *buf, size_t avail, size_t *len)
{
    if (buf == NULL || len == NULL) {
        return PDE_EINVAL;
    }
    return check_header(buf, avail, len);
}

/* Walks the record's patches: with out NULL only checks the layout and counts the
 * reals (*ncoef); otherwise writes them. Returns the byte position after the patches,
 * or 0 when the layout is corrupt. */
static size_t walk_patches(const uint8_t *buf, size_t end, int K, const quant *Q, pde_real *out,
                           pde_record *rec, size_t *ncoef)
{
    size_t pos = HEADER_BYTES, nc = 0;
    for (int k = 0; k < K; k++) {
        if (pos + PATCH_HEADER_BYTES > end) {
            return 0;
        }
        const uint8_t *h = buf + pos;
        int N = h[0];
        unsigned mask = h[2];
        float a = get_f32(h + 4), s = get_f32(h + 8), t = get_f32(h + 12);
        if (N > PDE_RECORD_MAX_MODES || mask > 15u || h[3] != 0 || !f32_ok(a) || !f32_ok(s) ||
            !f32_ok(t)) {
            return 0;
        }
        pos += PATCH_HEADER_BYTES;
        int nb = N + 1;
        if (pos + (size_t)nb > end) {
            return 0;
        }
        size_t nbits = 0;
        for (int blk = 0; blk < nb; blk++) {
            int w = buf[pos + (size_t)blk];
            if (w > 16) {
                return 0;
            }
            nbits += (size_t)w * (size_t)block_len(blk);
        }
        const uint8_t *wid = buf + pos;
        pos += (size_t)nb;
        size_t nbytes = (nbits + 7u) / 8u;
        if (pos + nbytes > end) {
            return 0;
        }
        /* padding bits are zero */
        if ((nbits & 7u) && (buf[pos + nbytes - 1u] >> (nbits & 7u)) != 0) {
            return 0;
        }
        bits b = {NULL, buf + pos, 0};
        for (int blk = 0; blk < nb; blk++) {
            for (int i = 0; i < block_len(blk); i++) {
                int idx = block_off(blk) + i;
                bool position = idx < 12 && ((mask >> (idx / 3)) & 1u);
                int32_t v = bits_get(&b, wid[blk]);
                if (!stored_ok(Q, v, position, idx % 3)) {
                    return 0;
                }
                if (out != NULL) {
                    out[nc + (size_t)idx] = dequantise(Q, v, position, idx % 3);
                }
            }
        }
        if (out != NULL) {
            pde_record_patch *p = &rec->patch[k];
            p->n_modes = N;
            p->conditions = h[1];
            p->origin_mask = mask;
            p->a = (pde_real)a;
            p->s = (pde_real)s;
            p->t = (pde_real)t;
            p->coef = out + nc;
        }
        nc += (size_t)PDE_RECORD_PATCH_COEFS(N);
        pos += nbytes;
    }
    *ncoef = nc;
    return pos;
}

int pde_record_decode(const uint8_t *buf, size_t len, pde_record *rec, pde_real *coef,
                      size_t coef_cap, size_t *coef_needed)
{
    if (buf == NULL || rec == NULL) {
        return PDE_EINVAL;
    }
    size_t L = 0;
    int err = check_header(buf, len, &L);
    if (err) {
        return err;
    }
    if (L != len) {
        return PDE_ECORRUPT;
    }
    size_t end = L - 4u;
    if (pde_record_crc32(0, buf, end) != get_u32(buf + end)) {
        return PDE_ECORRUPT;
    }
    int K = buf[10];
    uint32_t present = get_u32(buf + 12);
    /* version 1 knows flag bit 0, version 2 bits 0 and 1 */
    unsigned known = buf[4] == PDE_RECORD_VERSION_1 ? 1u : 1u | PDE_RECORD_FLAG_TEMPLATE;
    if ((buf[5] & ~known & 0xFFu) != 0 || buf[11] != 0 || K > PDE_RECORD_MAX_PATCHES ||
        (present >> PDE_REC_NKEYS) != 0u) {
        return PDE_ECORRUPT;
    }
    quant Q;
    Q.q32 = get_f32(buf + 24);
    Q.q = (pde_real)Q.q32;
    for (int d = 0; d < 3; d++) {
        Q.o32[d] = get_f32(buf + 28 + 4 * d);
        Q.o[d] = (pde_real)Q.o32[d];
    }
    if (!quant_ok(&Q)) {
        return PDE_ECORRUPT;
    }
    size_t nc = 0;
    size_t pos = walk_patches(buf, end, K, &Q, NULL, NULL, &nc);
    if (pos == 0 || pos + 4u * (size_t)popcount32(present) != end) {
        return PDE_ECORRUPT;
    }
    for (size_t p = pos; p < end; p += 4) {
        if (!f32_ok(get_f32(buf + p))) {
            return PDE_ECORRUPT;
        }
    }
    if (coef_needed != NULL) {
        *coef_needed = nc;
    }
    if (nc > 0 && (coef == NULL || coef_cap < nc)) {
        return PDE_ENOSPC;
    }
    pde_record r;
    pde_memset(&r, 0, sizeof(r));
    (void)walk_patches(buf, end, K, &Q, coef, &r, &nc);
    uint32_t lo = get_u32(buf + 16), hi = get_u32(buf + 20);
    r.captured_at = (int64_t)(((uint64_t)hi << 32) | (uint64_t)lo);
    r.margin_source = buf[5] & 1;
    r.from_template = (buf[5] & PDE_RECORD_FLAG_TEMPLATE) != 0;
    r.version = buf[4];
    r.quantum_mm = Q.q;
    for (int d = 0; d < 3; d++) {
        r.origin[d] = Q.o[d];
    }
    r.n_patches = K;
    r.present = present;
    for (int k = 0; k < PDE_REC_NKEYS; k++) {
        r.value[k] = PDE_R(0);
        if ((present >> k) & 1u) {
            r.value[k] = (pde_real)get_f32(buf + pos);
            pos += 4;
        }
    }
    *rec = r;
    return 0;
}

/* ---- from the measurement -------------------------------------------------------------------- */

static void set_key(pde_record *rec, int key, pde_real v)
{
    rec->value[key] = v;
    rec->present |= 1u << key;
}

void pde_record_set_metrics(pde_record *rec, const pde_wound_metrics *m)
{
    set_key(rec, PDE_REC_AREA, m->value.area_mm2);
    set_key(rec, PDE_REC_AREA_SD, m->sd.area_mm2);
    set_key(rec, PDE_REC_PROJECTED_AREA, m->value.projected_area_mm2);
    set_key(rec, PDE_REC_BED_AREA, m->value.bed_area_mm2);
    set_key(rec, PDE_REC_VOLUME, m->value.volume_mm3);
    set_key(rec, PDE_REC_VOLUME_SD, m->sd.volume_mm3);
    set_key(rec, PDE_REC_RAISED_VOLUME, m->value.raised_volume_mm3);
    set_key(rec, PDE_REC_RAISED_VOLUME_SD, m->sd.raised_volume_mm3);
    set_key(rec, PDE_REC_MAX_DEPTH, m->value.max_depth_mm);
    set_key(rec, PDE_REC_MAX_DEPTH_SD, m->sd.max_depth_mm);
    set_key(rec, PDE_REC_MEAN_DEPTH, m->value.mean_depth_mm);
    set_key(rec, PDE_REC_PERIMETER, m->value.perimeter_mm);
    set_key(rec, PDE_REC_PERIMETER_SD, m->sd.perimeter_mm);
    set_key(rec, PDE_REC_LENGTH, m->value.length_mm);
    set_key(rec, PDE_REC_LENGTH_SD, m->sd.length_mm);
    set_key(rec, PDE_REC_WIDTH, m->value.width_mm);
    set_key(rec, PDE_REC_WIDTH_SD, m->sd.width_mm);
    set_key(rec, PDE_REC_VALID_FRACTION, m->valid_fraction);
}
