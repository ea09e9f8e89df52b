/*
 * pdecore/record: one stored visit as a compact, versioned, CRC-checked binary: the
 * wound's PDE model (Bloor-Wilson patches, pdecore/bw) and its measurements.
 *
 * The model is generic: K patches, each with N Fourier modes, a smoothing parameter a,
 * the interior-curve parameters s, t and a condition-set id; its coefficients are
 * 3-vectors laid out per mode (docs/pdecore-bw.md, "coefficients"):
 *   mode 0:      c_0, c_1, c_2, c_3            (the cubic)
 *   mode n >= 1: a_n1, a_n2, a_n3, a_n4, b_n1, b_n2, b_n3, b_n4
 * each as x, y, z, so a patch holds PDE_RECORD_PATCH_COEFS(N) = 12 + 24 N reals. What
 * the basis functions are (their scaling, the condition set) is pdecore/bw's business;
 * the record stores the numbers and the parameters that give them meaning.
 *
 * Coefficients are quantised to integers of one step q (mm) for the whole record:
 * q = max(requested step (0.01 mm by default), PDE_RECORD_MIN_QUANTUM_MM, largest
 * |value| / 32767), rounded up to a float32, so that every value fits 16 bits as an
 * integer in -32767..32767; mode 0's coefficients flagged as positions are stored
 * relative to an origin (the mean of those positions). Every coefficient, the origin
 * and every value a stored integer stands for lie within PDE_RECORD_MAX_ABS_MM (far
 * beyond any scanner's reach, and small enough that no step of encoding or decoding
 * overflows in float). Each mode's block is bit-packed at the
 * width its largest value needs (at most 16 bits), so smooth wounds, whose high modes
 * are small, take far less than 16 bits a value. Decoding gives back every coefficient
 * within q / 2 of what was encoded (within q for a value less than q / 2 from
 * +-PDE_RECORD_MAX_ABS_MM, which is rounded inward), plus pde_real's rounding of
 * value - origin and back (in float a few ulps of the origin: 1e-5 mm at 150 mm); a, s, t, q, the origin and the measurements are
 * float32 (exact in the float build, 6e-8 relative in the double build).
 *
 * Size: 40 + sum over patches of (16 + N + 1 + packed bits / 8) + 4 per measurement
 * + 4 (CRC) bytes. One patch of N = 10 at 16 bits throughout (the worst case) and 24
 * measurements: 671 bytes. Two patches (bed and lid) of N = 10 fit 1 KiB when the
 * high modes are small, as they are for wounds (the size query says exactly).
 *
 * Binary layout, versions 1 and 2 (all fields little-endian):
 *   0   4  magic "WSRC"
 *   4   1  version (1 or 2)
 *   5   1  flags: bit 0 = margin proposed automatically; bit 1 (version 2 only) =
 *          a template, not scanned (pdecore/template: the patches were built from
 *          manual measurements); other bits 0
 *   6   2  total length L in bytes, CRC included
 *   8   2  L xor 0xFFFF
 *   10  1  K, patches (0..4)
 *   11  1  0
 *   12  4  present: bit k set when measurement k (enum pde_record_key) is stored
 *   16  8  captured_at, signed seconds since 1970-01-01 UTC (0: unknown)
 *   24  4  q, float32 > 0, mm
 *   28  12 origin, 3 x float32, mm
 *   40  per patch: N (u8, 0..16), condition set (u8), origin mask (u8, bits 0..3),
 *       0 (u8), a, s, t (3 x float32), N + 1 block widths (u8, 0..16), then the
 *       blocks' values (mode 0: 12, mode n: 24) as two's-complement integers of their
 *       block's width, packed least significant bit first, the patch padded to a byte
 *   ..  the present measurements as float32, in key order
 *   L-4 4  CRC-32 (IEEE 802.3, reflected, as zlib's crc32) of bytes 0 .. L-5
 * Versions: version 2 adds flag bit 1 and nothing else. The encoder writes the lowest
 * version that holds the record (1 unless from_template is set), so scanned visits stay
 * readable by version-1 decoders; the decoder reads both and reports which
 * (pde_record.version). A version-1 record with bit 1 set is refused, as version 1
 * always refused unknown bits.
 * Decoding refuses (PDE_ECORRUPT) a wrong magic, an unknown version, a length that
 * disagrees with its complement or with the buffer, a CRC mismatch, nonzero reserved
 * bits, out-of-range counts or widths, a layout that does not end at L - 4,
 * non-finite floats, a step outside PDE_RECORD_MIN_QUANTUM_MM..MAX_QUANTUM_MM, a stored
 * integer of -32768, and an origin or a value beyond PDE_RECORD_MAX_ABS_MM: it accepts
 * exactly the numbers the encoder writes, so a decoded record always encodes again
 * (to within q / 2 of itself), in the float build and the double build alike. The CRC catches every single-bit and every burst error up to 32
 * bits; the complemented length catches a damaged length field on its own.
 *
 * Stack bound: 1024 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py). Stack bound of pde_record_bed_rms: 8960 bytes (it imports
 * the model's patches).
 */
#ifndef PDECORE_RECORD_H
#define PDECORE_RECORD_H

#include "pdecore/pde.h"
#include "pdecore/wound.h"

#ifdef __cplusplus
extern "C" {
#endif

/* the newest version this code writes and reads, and the first (still read, and still
 * written when a record needs nothing newer) */
#define PDE_RECORD_VERSION 2
#define PDE_RECORD_VERSION_1 1
/* flag bit 1 of version 2: a template, not scanned */
#define PDE_RECORD_FLAG_TEMPLATE 2u
#define PDE_RECORD_MAX_PATCHES 4
#define PDE_RECORD_MAX_MODES 16
/* reals per patch of n modes: (4 + 8 n) 3-vectors */
#define PDE_RECORD_PATCH_COEFS(n) (12 + 24 * (n))
/* the default quantisation step, mm */
#define PDE_RECORD_QUANTUM_MM 0.01
/* the smallest step (a smaller requested one is raised to it) and the largest
 * requested step (beyond it PDE_EINVAL), mm */
#define PDE_RECORD_MIN_QUANTUM_MM 1e-6
#define PDE_RECORD_MAX_QUANTUM_MM 1000.0
/* the largest |coefficient| a record holds, mm (1 km; a float32 exactly) */
#define PDE_RECORD_MAX_ABS_MM 1e6

/* One Bloor-Wilson patch. */
typedef struct pde_record_patch {
    int n_modes;             /* N, 0..PDE_RECORD_MAX_MODES */
    int conditions;          /* condition-set id, 0..255, as pdecore/bw defines it */
    unsigned origin_mask;    /* bit k (k < 4): mode 0's coefficient c_k is a position */
    pde_real a, s, t;        /* smoothing parameter and interior-curve parameters */
    /* PDE_RECORD_PATCH_COEFS(n_modes) reals, the layout above. Encoding reads them;
     * decoding points this into the caller's coefficient storage. */
    const pde_real *coef;
} pde_record_patch;

/* The measurements a record can hold (docs/measurements.md keys). Keys are only ever
 * appended; a decoder of this version knows them all. */
enum pde_record_key {
    PDE_REC_AREA = 0,          /* area_mm2 */
    PDE_REC_AREA_SD,
    PDE_REC_PROJECTED_AREA,    /* projected_area_mm2 */
    PDE_REC_BED_AREA,          /* bed_area_mm2 */
    PDE_REC_VOLUME,            /* volume_mm3 */
    PDE_REC_VOLUME_SD,
    PDE_REC_RAISED_VOLUME,     /* raised_volume_mm3 */
    PDE_REC_RAISED_VOLUME_SD,
    PDE_REC_MAX_DEPTH,         /* max_depth_mm */
    PDE_REC_MAX_DEPTH_SD,
    PDE_REC_MEAN_DEPTH,        /* mean_depth_mm */
    PDE_REC_PERIMETER,         /* perimeter_mm */
    PDE_REC_PERIMETER_SD,
    PDE_REC_LENGTH,            /* length_mm */
    PDE_REC_LENGTH_SD,
    PDE_REC_WIDTH,             /* width_mm */
    PDE_REC_WIDTH_SD,
    PDE_REC_VALID_FRACTION,    /* valid_fraction (in the margin) */
    PDE_REC_MODEL_RMS,         /* the model's reconstruction RMS against the bed, mm */
    PDE_REC_MODEL_AREA,        /* area from the model, mm^2 */
    PDE_REC_MODEL_VOLUME,      /* volume from the model, mm^3 */
    PDE_REC_DENSITY,           /* g / cm^3 */
    PDE_REC_MASS,              /* density x volume, g */
    PDE_REC_SOLID_MASS,        /* through the solid mapping, g */
    PDE_REC_NKEYS
};

/* A record in memory. */
typedef struct pde_record {
    int64_t captured_at;     /* seconds since 1970-01-01 UTC; 0 unknown */
    int margin_source;       /* 0 the clinician's outline, 1 proposed automatically */
    /* encode: the requested step (0 or less: PDE_RECORD_QUANTUM_MM); decode: the
     * step the record used */
    pde_real quantum_mm;
    pde_real origin[3];      /* decode: the origin the record used (encode sets none) */
    int n_patches;           /* 0..PDE_RECORD_MAX_PATCHES */
    pde_record_patch patch[PDE_RECORD_MAX_PATCHES];
    uint32_t present;        /* bit k: value[k] holds measurement k */
    pde_real value[PDE_REC_NKEYS];
    /* 1: a template built from manual measurements, not a scan (version 2's flag);
     * 0: scanned. Zero-initialised callers of version 1 get a scan. */
    int from_template;
    int version;             /* decode: the version the record was read from (1 or 2);
                              * encode ignores it */
} pde_record;

/* Copies a measurement's figures into rec->value and sets their present bits (area,
 * projected and bed area, volumes, depths, perimeter, length, width, their sds and the
 * valid fraction). Other keys are left as they are. */
void pde_record_set_metrics(pde_record *rec, const pde_wound_metrics *m);

/* Encodes rec into buf (cap bytes). With buf NULL, only sets *len to the size the
 * record needs. Returns 0 and *len, or
 *   PDE_EINVAL  a count, condition id, mask or key out of range, a NULL coef, or a
 *               requested step above PDE_RECORD_MAX_QUANTUM_MM;
 *   PDE_EDOM    a coefficient, parameter or present measurement not finite;
 *   PDE_ERANGE  a coefficient beyond PDE_RECORD_MAX_ABS_MM, or a parameter or
 *               measurement too large for float32;
 *   PDE_ENOSPC  cap < *len (*len is the size needed; buf is not written). */
int pde_record_encode(const pde_record *rec, uint8_t *buf, size_t cap, size_t *len);

/* Reads a record's length from its header (magic, version and the complemented length
 * checked, not the CRC), for a store that keeps records in larger slots. Returns 0 and
 * *len, or PDE_ECORRUPT, PDE_EINVAL. */
int pde_record_peek(const uint8_t *buf, size_t avail, size_t *len);

/* Decodes the record of exactly len bytes. Coefficients go to coef (coef_cap reals),
 * patch by patch; rec's patches point into it. *coef_needed (may be NULL) is set to
 * the reals the record holds, also on PDE_ENOSPC. Returns 0, or PDE_ECORRUPT (see
 * above), PDE_ENOSPC (coef_cap too small, after the record was checked), PDE_EINVAL.
 * On failure *rec is left unchanged. */
int pde_record_decode(const uint8_t *buf, size_t len, pde_record *rec, pde_real *coef,
                      size_t coef_cap, size_t *coef_needed);

/* ---- the record's check -------------------------------------------------------------- */

/* Workspace for pde_record_bed_rms on this record (the coefficients, the rebuilt bed
 * patch and pde_model_rms's workspace); 0 when the record cannot be read. */
size_t pde_record_bed_rms_workspace_size(const uint8_t *buf, size_t len);

/* How closely the bed rebuilt from an encoded record (its patch 0) matches the measured
 * bed: pde_model_rms of the rebuilt patch against cloud over at most max_points samples
 * (pdecore/model.h), into *out. Returns 0, the decoder's codes, PDE_EEMPTY (no patch),
 * PDE_ENOSPC, or pde_model_patch_import's and pde_model_rms's codes. */
struct pde_model_cloud;
struct pde_model_rms_info;
int pde_record_bed_rms(const uint8_t *buf, size_t len, const struct pde_model_cloud *cloud,
                       int max_points, void *work, size_t work_bytes,
                       struct pde_model_rms_info *out);

/* CRC-32 (IEEE 802.3 polynomial, reflected, initial and final xor 0xFFFFFFFF: zlib's
 * crc32), continued from crc (0 to start): pde_record_crc32(0, "123456789", 9) is
 * 0xCBF43926. */
uint32_t pde_record_crc32(uint32_t crc, const uint8_t *p, size_t n);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_RECORD_H */
