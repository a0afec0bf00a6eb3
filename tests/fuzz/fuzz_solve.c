/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * fuzz_solve.c - libFuzzer target for flowcal_solve(): the input bytes choose the
 * sample count, every option, the workspace and the flow; the target checks the
 * header's contract on every call (status, outputs, no write past any buffer, the input
 * left as it was) and aborts on any breach.
 *
 * Input layout (all little-endian; bytes past the end read as 0, so a short input
 * means defaults, and flow values past the end come from a PRNG seeded by the input):
 *   [0..1]  n = u16 % 301
 *   [2]     bit 0 opt = NULL, bit 1 flow = NULL, bit 2 result = NULL,
 *           bit 3 inliers, bit 4 depth, bit 5 points (1 = pass a buffer),
 *           bits 6-7 encoding of a flow value: 0 float32, 1 raw flowcal_real,
 *           2 int16 * 2^(e - 8), 3 int8 (small integers, many duplicates)
 *   [3]     workspace: bits 0-1 0 exact size, 1 too small, 2 larger, 3 NULL;
 *           bit 2 call twice (second time the workspace is filled differently and
 *           the result must be bit-identical); bits 4-7 misalignment 0..15 bytes
 *   [4]     workspace delta (bytes short or extra)
 *   [5]     bit 0 zero flow (u = v = 0), bit 1 all zero, bit 2 only k distinct
 *           samples (repeated), bit 3 points on a line, bit 4 duplicate one pair;
 *           bits 5-7 e for the int16 encoding
 *   [6]     parameter of [5]: k = 1 + b % 8, the line's slope, the pair
 *   [7]     number of patches, % 32
 *   [8..11] option selectors, 2 bits per field in flowcal_options order (cx first):
 *           0 default, 1 in range, 2 special (out of range, NaN, Inf, boundary),
 *           3 raw bits; each non-default field then reads its bytes, in order
 *           (in range: cx, cy int16 quarter pixels; a real one byte over its range;
 *           estimator, flags one byte; max_iterations, seed, max_samples u16);
 *           the last two bits choose model, focal and refine together
 *   then    patches, 4 bytes each: u16 sample, field (% 4: x y u v), kind (below)
 *   then    4n flow values in the chosen encoding (x, y, u, v per sample)
 */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "flowcal.h"
#include "fuzz_util.h"

#define N_MAX 300u

#if defined(FLOWCAL_REAL_FLOAT)
#define REAL_BIG ((flowcal_real)1e38f)
#define REAL_MAXV ((flowcal_real)3.40282347e38f)
#define REAL_MIN_NORMAL ((flowcal_real)1.17549435e-38f)
#define REAL_SUBNORMAL ((flowcal_real)1.4e-45f)
#define REAL_EPSILON ((flowcal_real)1.19209290e-7f)
#else
#define REAL_BIG ((flowcal_real)1e300)
#define REAL_MAXV ((flowcal_real)1.7976931348623157e308)
#define REAL_MIN_NORMAL ((flowcal_real)2.2250738585072014e-308)
#define REAL_SUBNORMAL ((flowcal_real)4.9406564584124654e-324)
#define REAL_EPSILON ((flowcal_real)2.220446049250313e-16)
#endif

/* The special reals, used by the patches and by the "special" option choice. */
static flowcal_real special_real(uint8_t k)
{
    switch (k % 20u) {
    case 0: return (flowcal_real)NAN;
    case 1: return (flowcal_real)INFINITY;
    case 2: return -(flowcal_real)INFINITY;
    case 3: return REAL_SUBNORMAL;
    case 4: return -REAL_SUBNORMAL;
    case 5: return REAL_BIG;
    case 6: return -REAL_BIG;
    case 7: return 0;
    case 8: return -(flowcal_real)0;
    case 9: return REAL_MAXV;
    case 10: return REAL_MIN_NORMAL;
    case 11: return REAL_EPSILON;
    case 12: return 1;
    case 13: return -1;
    case 14: return (flowcal_real)0.5;
    case 15: return (flowcal_real)0.9;
    case 16: return (flowcal_real)0.9999;
    case 17: return (flowcal_real)1e-30;
    case 18: return (flowcal_real)1e6;
    default: return (flowcal_real)1e18;
    }
}

static flowcal_real raw_real(fuzz_reader *r)
{
    flowcal_real x = 0;
    unsigned char b[sizeof(flowcal_real)];
    size_t i;
    for (i = 0; i < sizeof b; i++) {
        b[i] = fuzz_u8(r);
    }
    memcpy(&x, b, sizeof x);
    return x;
}

/* One option real: sel 1 in [lo, hi] in 255 steps, 2 a special value, 3 raw bits. */
static flowcal_real opt_real(fuzz_reader *r, unsigned sel, flowcal_real def,
                             flowcal_real lo, flowcal_real hi)
{
    uint8_t b;
    switch (sel) {
    case 1:
        b = fuzz_u8(r);
        return lo + (hi - lo) * (flowcal_real)b / (flowcal_real)255;
    case 2: return special_real(fuzz_u8(r));
    case 3: return raw_real(r);
    default: return def;
    }
}

/* A principal-point coordinate: sel 1 is int16 / 4, quarter pixels. */
static flowcal_real opt_pixel(fuzz_reader *r, unsigned sel, flowcal_real def)
{
    if (sel == 1) {
        return (flowcal_real)(int16_t)fuzz_u16(r) / 4;
    }
    return opt_real(r, sel, def, 0, 0);
}

static uint32_t special_u32(uint8_t k)
{
    static const uint32_t v[] = {0u, 1u, 2u, 7u, 8u, 1000u, 1001u, 100000u, 100001u,
                                 0x7FFFFFFFu, 0x80000000u, 0xFFFFFFFFu};
    return v[k % (sizeof v / sizeof v[0])];
}

static uint32_t opt_u32(fuzz_reader *r, unsigned sel, uint32_t def, uint32_t lo,
                        uint32_t span)
{
    switch (sel) {
    case 1: return lo + (uint32_t)fuzz_u16(r) % span;
    case 2: return special_u32(fuzz_u8(r));
    case 3: return fuzz_u32(r);
    default: return def;
    }
}

static int opt_flag(fuzz_reader *r, unsigned sel, int def)
{
    switch (sel) {
    case 1: return fuzz_u8(r) & 1;
    case 2: return (int)special_u32(fuzz_u8(r)); /* 2, 7, -1, INT_MIN, ... */
    case 3: return (int)fuzz_u32(r);
    default: return def;
    }
}

static void read_options(fuzz_reader *r, flowcal_options *o)
{
    uint32_t sel = fuzz_u32(r);
    unsigned s[16];
    int i;
    memset(o, 0, sizeof *o); /* padding too, for the memcmp of the unchanged check */
    for (i = 0; i < 16; i++) {
        s[i] = (unsigned)(sel >> (2 * i)) & 3u;
    }
    flowcal_options_init(o);
    o->cx = opt_pixel(r, s[0], o->cx);
    o->cy = opt_pixel(r, s[1], o->cy);
    switch (s[2]) {
    case 1: o->estimator = (flowcal_estimator)(fuzz_u8(r) % 3u); break;
    case 2: o->estimator = (flowcal_estimator)special_u32(fuzz_u8(r)); break;
    case 3: o->estimator = (flowcal_estimator)fuzz_u32(r); break;
    default: break;
    }
    o->noise_ratio = opt_real(r, s[3], o->noise_ratio, (flowcal_real)0.01, 100);
    /* in range but kept cheap: at most 200 IRLS iterations, 2000 LMedS samples; the
     * special values reach the limits 1000 and 100000 */
    o->max_iterations = opt_u32(r, s[4], o->max_iterations, 1u, 200u);
    o->tolerance = opt_real(r, s[5], o->tolerance, REAL_EPSILON, (flowcal_real)0.1);
    o->degeneracy_tol =
        opt_real(r, s[6], o->degeneracy_tol, REAL_EPSILON, (flowcal_real)0.5);
    o->robust = opt_flag(r, s[7], o->robust);
    o->seed = opt_u32(r, s[8], o->seed, 0u, 65536u);
    o->outlier_fraction = opt_real(r, s[9], o->outlier_fraction, 0, (flowcal_real)0.9);
    o->confidence =
        opt_real(r, s[10], o->confidence, (flowcal_real)0.5, (flowcal_real)0.9999);
    o->adaptive = opt_flag(r, s[11], o->adaptive);
    o->max_samples = opt_u32(r, s[12], o->max_samples, 1u, 2000u);
    o->inlier_k = opt_real(r, s[13], o->inlier_k, (flowcal_real)0.1, 10);
    o->reclassify = opt_flag(r, s[14], o->reclassify);
    /* the last two bits choose model, focal and refine together */
    switch (s[15]) {
    case 1:
        o->model = (flowcal_model)(fuzz_u8(r) % 4u);
        o->focal = opt_real(r, 1, 0, 50, 5000);
        break;
    case 2:
        o->model = (flowcal_model)special_u32(fuzz_u8(r));
        o->focal = special_real(fuzz_u8(r));
        o->refine = opt_flag(r, 2, 1);
        break;
    case 3:
        o->model = (flowcal_model)fuzz_u32(r);
        o->focal = raw_real(r);
        o->refine = opt_flag(r, 1, 1);
        break;
    default: break;
    }
    /* Cost cap of the harness, not of the library: each LMedS sample costs a seven-
     * point solve (a 9x9 Jacobi), about 0.14 ms under ASan, and with adaptive sampling
     * and a poor fit the count goes to max_samples, so 100000 would take 14 s, and
     * fuzzing would spend its time there. The cap keeps an input under 1.5 s, 40 times
     * below tools/ci/fuzz.sh's -timeout=60 (a hang guard, not a speed test). A large
     * valid cap stays in when the sample count cannot grow to it (adaptive off,
     * outlier fraction <= 0.5: at most 1174 samples). */
    if (o->max_samples > 10000u && o->max_samples <= 100000u &&
        (o->adaptive != 0 || !(o->outlier_fraction <= (flowcal_real)0.5))) {
        o->max_samples = 10000u;
    }
}

/* The documented ranges of flowcal.h, to know when FLOWCAL_OK is allowed at all. */
static int options_valid(const flowcal_options *o)
{
    return isfinite(o->cx) && isfinite(o->cy) && (unsigned)o->estimator <= 2u &&
           o->noise_ratio > 0 && isfinite(o->noise_ratio) && o->max_iterations >= 1u &&
           o->max_iterations <= 1000u && o->tolerance > 0 && isfinite(o->tolerance) &&
           o->degeneracy_tol > 0 && o->degeneracy_tol < 1 &&
           (o->robust == 0 || o->robust == 1) && o->outlier_fraction >= 0 &&
           o->outlier_fraction <= (flowcal_real)0.9 && o->confidence >= (flowcal_real)0.5 &&
           o->confidence <= (flowcal_real)0.9999 && (o->adaptive == 0 || o->adaptive == 1) &&
           o->max_samples >= 1u && o->max_samples <= 100000u && o->inlier_k > 0 &&
           isfinite(o->inlier_k) && (o->reclassify == 0 || o->reclassify == 1) &&
           (unsigned)o->model <= (unsigned)FLOWCAL_MODEL_AUTO &&
           (o->refine == 0 || o->refine == 1) && isfinite(o->focal) &&
           isfinite(o->line_delay) &&
           !(o->model != FLOWCAL_MODEL_FREE && o->model != FLOWCAL_MODEL_AUTO &&
             o->refine == 0) &&
           !(o->model == FLOWCAL_MODEL_KNOWN_FOCAL && !(o->focal > 0));
}

static uint64_t splitmix(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static flowcal_real read_value(fuzz_reader *r, unsigned enc, unsigned e, uint64_t *prng,
                               unsigned field)
{
    size_t need = enc == 0 ? 4u : enc == 1 ? sizeof(flowcal_real) : enc == 2 ? 2u : 1u;
    if (r->left < need) {
        /* out of bytes: a plausible pixel position or flow from the PRNG */
        double u = (double)(splitmix(prng) >> 11) * (1.0 / 9007199254740992.0);
        return (flowcal_real)(field < 2u ? 640.0 * u : 20.0 * u - 10.0);
    }
    switch (enc) {
    case 0: {
        float f;
        unsigned char b[4];
        (void)fuzz_bytes(r, b, 4);
        memcpy(&f, b, 4);
        return (flowcal_real)f;
    }
    case 1: return raw_real(r);
    case 2: return (flowcal_real)ldexp((double)(int16_t)fuzz_u16(r), (int)e - 8);
    default: return (flowcal_real)((int)fuzz_u8(r) - 128);
    }
}

static flowcal_real *field_ptr(flowcal_flow *s, unsigned f)
{
    switch (f % 4u) {
    case 0: return &s->x;
    case 1: return &s->y;
    case 2: return &s->u;
    default: return &s->v;
    }
}

/* One of the enum's values: 0 or negative, and named by flowcal_status_str() (which
 * says "unknown" for anything else), so a code added to the header is accepted
 * as soon as it has a name. */
static int is_status(flowcal_status st)
{
    return (int)st <= 0 && strcmp(flowcal_status_str(st), "unknown") != 0;
}

static int finite_all(const flowcal_real *a, size_t k)
{
    size_t i;
    for (i = 0; i < k; i++) {
        if (!isfinite(a[i])) {
            return 0;
        }
    }
    return 1;
}

#define RES_FILL 0xCD
#define OUT_FILL 0x5A

typedef struct call_out {
    flowcal_status st;
    fuzz_buf res, inl, dep, pts;
} call_out;

/* FLOWCAL_FUZZ_VERBOSE=1: one line per call; =2: the flow too, as x,y,u,v CSV with
 * every digit (what the flowcal program reads), for a reproducer without the
 * fuzzer. */
static int verbose(void)
{
    static int v = -1;
    if (v < 0) {
        const char *e = getenv("FLOWCAL_FUZZ_VERBOSE");
        v = (e == NULL) ? 0 : (e[0] == '2') ? 2 : 1;
    }
    return v;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_reader r = {data, size};
    flowcal_options opt;
    const flowcal_options *optp;
    flowcal_flow *flow = NULL, *copy;
    fuzz_buf fb, wb;
    call_out out[2];
    size_t n, i, need, work_size, mis, nflow;
    uint8_t b2, b3, b4, b5, b6, npatch;
    unsigned enc, e;
    int ncalls, c;
    uint64_t prng = 0x1234567u;

    for (i = 0; i < size; i++) {
        prng = prng * 1099511628211ull + data[i];
    }
    n = fuzz_u16(&r) % (N_MAX + 1u);
    b2 = fuzz_u8(&r);
    b3 = fuzz_u8(&r);
    b4 = fuzz_u8(&r);
    b5 = fuzz_u8(&r);
    b6 = fuzz_u8(&r);
    npatch = (uint8_t)(fuzz_u8(&r) % 32u);
    enc = (unsigned)(b2 >> 6);
    e = (unsigned)(b5 >> 5);
    read_options(&r, &opt);
    optp = (b2 & 1u) ? NULL : &opt;

    /* The flow, in an exact-size heap block so ASan sees any read past sample n-1. */
    nflow = n > 0 ? n : 1u;
    fuzz_buf_alloc(&fb, nflow * sizeof(flowcal_flow), 0, 0);
    flow = (flowcal_flow *)fb.data;
    {
        uint8_t pb[32][4];
        for (i = 0; i < npatch; i++) {
            size_t k;
            for (k = 0; k < 4; k++) {
                pb[i][k] = fuzz_u8(&r);
            }
        }
        for (i = 0; i < n; i++) {
            flow[i].x = read_value(&r, enc, e, &prng, 0);
            flow[i].y = read_value(&r, enc, e, &prng, 1);
            flow[i].u = read_value(&r, enc, e, &prng, 2);
            flow[i].v = read_value(&r, enc, e, &prng, 3);
        }
        if (n > 0) {
            if (b5 & 1u) {
                for (i = 0; i < n; i++) {
                    flow[i].u = 0;
                    flow[i].v = 0;
                }
            }
            if (b5 & 2u) {
                memset(flow, 0, n * sizeof *flow);
            }
            if (b5 & 4u) {
                size_t k = 1u + b6 % 8u;
                for (i = k; i < n; i++) {
                    flow[i] = flow[i % k];
                }
            }
            if (b5 & 8u) {
                flowcal_real slope = (flowcal_real)((int)b6 - 128) / 16;
                for (i = 0; i < n; i++) {
                    flow[i].y = slope * flow[i].x + 60;
                }
            }
            if (b5 & 16u) {
                flow[b6 % n] = flow[(size_t)(b6 / 2u) % n];
            }
            for (i = 0; i < npatch; i++) {
                size_t at = (size_t)(pb[i][0] | (pb[i][1] << 8)) % n;
                uint8_t kind = pb[i][3];
                if (kind >= 240u) {
                    flow[at] = flow[(size_t)(kind - 240u) % n]; /* a duplicate */
                } else {
                    *field_ptr(&flow[at], pb[i][2]) = special_real(kind);
                }
            }
        }
    }
    copy = (flowcal_flow *)malloc(nflow * sizeof(flowcal_flow));
    if (copy == NULL) {
        abort();
    }
    memcpy(copy, flow, nflow * sizeof(flowcal_flow));

    /* The workspace. */
    need = flowcal_workspace_size(n, optp);
    FUZZ_CHECK(need == flowcal_workspace_size(n, NULL));
    FUZZ_CHECK(need >= n * (sizeof(flowcal_real) + 1u) && need > 0);
    FUZZ_CHECK(need == FLOWCAL_WORKSPACE_SIZE(n));
    switch (b3 & 3u) {
    case 1: work_size = need - 1u - (size_t)b4 % need; break;
    case 2: work_size = need + b4; break;
    default: work_size = need; break;
    }
    mis = (size_t)(b3 >> 4);
    fuzz_buf_alloc(&wb, work_size, mis, 0xEE);
    ncalls = (b3 & 4u) ? 2 : 1;

    for (c = 0; c < ncalls; c++) {
        call_out *o = &out[c];
        flowcal_result *res;
        void *work = ((b3 & 3u) == 3u) ? NULL : wb.data;
        if (c == 1) {
            /* the workspace's contents must not matter: NaN-ish garbage this time */
            memset(wb.data, 0xFF, work_size);
        }
        fuzz_buf_alloc(&o->res, sizeof(flowcal_result), 0, RES_FILL);
        fuzz_buf_alloc(&o->inl, (b2 & 8u) ? nflow : 0u, 0, OUT_FILL);
        fuzz_buf_alloc(&o->dep, (b2 & 16u) ? nflow * sizeof(flowcal_real) : 0u, 0,
                       OUT_FILL);
        fuzz_buf_alloc(&o->pts, (b2 & 32u) ? 3u * nflow * sizeof(flowcal_real) : 0u, 0,
                       OUT_FILL);
        res = (b2 & 4u) ? NULL : (flowcal_result *)o->res.data;
        o->st = flowcal_solve((b2 & 2u) ? NULL : flow, n, optp, work, work_size, res,
                              (b2 & 8u) ? (uint8_t *)o->inl.data : NULL,
                              (b2 & 16u) ? (flowcal_real *)o->dep.data : NULL,
                              (b2 & 32u) ? (flowcal_real *)o->pts.data : NULL);
        if (verbose()) {
            fprintf(stderr, "n=%zu work=%zu/%zu mis=%zu status=%s", n, work_size, need,
                    mis, flowcal_status_str(o->st));
            if (res != NULL) {
                fprintf(stderr, " inliers=%zu samples=%u iterations=%u f=%g",
                        res->n_inliers, (unsigned)res->samples,
                        (unsigned)res->iterations,
                        o->st == FLOWCAL_OK ? (double)res->calib.f : 0.0);
            }
            fprintf(stderr, "\n");
            if (n > 0) {
                fprintf(stderr, "  flow[0] = %g %g %g %g\n", (double)flow[0].x,
                        (double)flow[0].y, (double)flow[0].u, (double)flow[0].v);
            }
            if (verbose() == 2 && c == 0) {
                size_t j;
                fprintf(stderr, "x,y,u,v\n");
                for (j = 0; j < n; j++) {
                    fprintf(stderr, "%.17g,%.17g,%.17g,%.17g\n", (double)flow[j].x,
                            (double)flow[j].y, (double)flow[j].u, (double)flow[j].v);
                }
            }
            fprintf(stderr,
                    "  opt%s: cx %g cy %g est %d noise_ratio %g max_it %u tol %g "
                    "degeneracy_tol %g robust %d seed %u eps %g P %g adaptive %d "
                    "max_samples %u inlier_k %g reclassify %d\n",
                    optp ? "" : " (NULL: defaults)", (double)opt.cx, (double)opt.cy,
                    (int)opt.estimator, (double)opt.noise_ratio,
                    (unsigned)opt.max_iterations, (double)opt.tolerance,
                    (double)opt.degeneracy_tol, opt.robust, (unsigned)opt.seed,
                    (double)opt.outlier_fraction, (double)opt.confidence, opt.adaptive,
                    (unsigned)opt.max_samples, (double)opt.inlier_k, opt.reclassify);
        }

        /* ---- the contract ---- */
        FUZZ_CHECK(is_status(o->st));
        FUZZ_CHECK(memcmp(flow, copy, n * sizeof *flow) == 0); /* input unchanged */
        if (optp != NULL) {
            flowcal_options again;
            fuzz_reader r2 = {data + 8, size > 8 ? size - 8 : 0};
            read_options(&r2, &again);
            FUZZ_CHECK(memcmp(&again, &opt, sizeof opt) == 0); /* options unchanged */
        }
        if (res == NULL || (b2 & 2u)) {
            FUZZ_CHECK(o->st == FLOWCAL_ERR_BAD_ARG);
        }
        if (o->st == FLOWCAL_OK) {
            /* only a valid call may succeed */
            FUZZ_CHECK(optp == NULL || options_valid(optp));
            FUZZ_CHECK(n >= FLOWCAL_MIN_POINTS);
            FUZZ_CHECK(work != NULL && work_size >= need);
        }
        if (res != NULL) {
            uint32_t max_it = optp ? optp->max_iterations : 30u;
            uint32_t max_s = optp ? optp->max_samples : 500u;
            int robust = optp ? optp->robust : 1;
            FUZZ_CHECK(res->status == o->st);
            FUZZ_CHECK(res->n == n);
            FUZZ_CHECK(res->n_inliers <= n);
            if (optp == NULL || options_valid(optp)) {
                FUZZ_CHECK(res->iterations <= max_it);
                FUZZ_CHECK(res->samples <= max_s);
                FUZZ_CHECK(robust || res->samples == 0);
            } else {
                /* refused before any work */
                FUZZ_CHECK(res->iterations == 0 && res->samples == 0);
                FUZZ_CHECK(res->n_inliers == 0);
            }
            FUZZ_CHECK(isfinite(res->sigma) && res->sigma >= 0);
        }
        if (res != NULL && o->st == FLOWCAL_OK) {
            const flowcal_calibration *k = &res->calib;
            double vn = 0, cw = 0;
            size_t j;
            flowcal_fusion fu;
            FUZZ_CHECK(isfinite(k->f) && k->f > 0);
            FUZZ_CHECK(isfinite(k->fdot));
            /* deviations: finite and >= 0, FLOWCAL_REAL_MAX for "not fixed"; f fixed
             * (the refinement's sd under f / 2, else focal_undetermined, then taken through
             * q = 1/f^2: model.c's q_halfwidth(), finite there) unless f is given */
            FUZZ_CHECK(res->f_sigma >= 0 && res->fdot_sigma >= 0 && res->v_dir_sigma >= 0);
            FUZZ_CHECK(finite_all(res->omega_sigma, 3) && isfinite(res->v_dir_sigma));
            FUZZ_CHECK(isfinite(res->f_sigma) &&
                       (double)res->f_sigma <
                           (sizeof(flowcal_real) == sizeof(float) ? (double)FLT_MAX : DBL_MAX));
            /* what a frame gives the fusion: a named status, a finite state */
            flowcal_fusion_init(&fu, 0);
            FUZZ_CHECK(is_status(flowcal_fusion_add(&fu, k->f, res->f_sigma)));
            FUZZ_CHECK(is_status(flowcal_fusion_add(&fu, k->f * 2, res->f_sigma)));
            FUZZ_CHECK(isfinite(fu.f) && isfinite(fu.f_sigma) && fu.f_sigma >= 0);
            FUZZ_CHECK(finite_all(k->omega, 3) && finite_all(k->v_dir, 3));
            for (j = 0; j < 3; j++) {
                vn += (double)k->v_dir[j] * (double)k->v_dir[j];
            }
            FUZZ_CHECK(fabs(sqrt(vn) - 1.0) <= 1e-3);
            FUZZ_CHECK(finite_all(res->C, 9) && finite_all(res->W, 9));
            for (j = 0; j < 9; j++) {
                cw += (double)res->C[j] * (double)res->C[j] +
                      (double)res->W[j] * (double)res->W[j];
            }
            FUZZ_CHECK(fabs(cw - 1.0) <= 1e-3);
            for (j = 0; j < 3; j++) {
                size_t a;
                FUZZ_CHECK(res->W[4 * j] == 0);
                for (a = 0; a < 3; a++) {
                    FUZZ_CHECK(res->C[3 * j + a] == res->C[3 * a + j]);
                    FUZZ_CHECK(res->W[3 * j + a] == -res->W[3 * a + j]);
                }
            }
            FUZZ_CHECK(res->n_inliers >= FLOWCAL_MIN_POINTS);
            if (b2 & 8u) {
                const uint8_t *inl = (const uint8_t *)o->inl.data;
                size_t cnt = 0;
                for (j = 0; j < n; j++) {
                    FUZZ_CHECK(inl[j] == 0 || inl[j] == 1);
                    cnt += inl[j];
                }
                FUZZ_CHECK(cnt == res->n_inliers);
            }
            if (b2 & 16u) {
                FUZZ_CHECK(finite_all((const flowcal_real *)o->dep.data, n));
            }
            if (b2 & 32u) {
                FUZZ_CHECK(finite_all((const flowcal_real *)o->pts.data, 3u * n));
            }
            if ((b2 & 48u) == 48u) {
                const flowcal_real *d = (const flowcal_real *)o->dep.data;
                const flowcal_real *p = (const flowcal_real *)o->pts.data;
                for (j = 0; j < n; j++) {
                    FUZZ_CHECK(memcmp(&p[3 * j + 2], &d[j], sizeof d[j]) == 0);
                }
            }
        } else {
            /* on failure: the estimates and the output arrays are left alone */
            if (res != NULL) {
                const unsigned char *rb = (const unsigned char *)res;
                size_t j;
                for (j = offsetof(flowcal_result, C); j < offsetof(flowcal_result, n);
                     j++) {
                    FUZZ_CHECK(rb[j] == RES_FILL);
                }
            }
            FUZZ_CHECK(fuzz_buf_untouched(&o->inl, OUT_FILL));
            FUZZ_CHECK(fuzz_buf_untouched(&o->dep, OUT_FILL));
            FUZZ_CHECK(fuzz_buf_untouched(&o->pts, OUT_FILL));
        }
    }
    if (ncalls == 2) {
        /* same input, other workspace garbage: the same answer, bit for bit */
        FUZZ_CHECK(out[0].st == out[1].st);
        if (!(b2 & 4u)) {
            const flowcal_result *a = (const flowcal_result *)out[0].res.data;
            const flowcal_result *b = (const flowcal_result *)out[1].res.data;
            FUZZ_CHECK(a->n_inliers == b->n_inliers && a->samples == b->samples &&
                       a->iterations == b->iterations);
            FUZZ_CHECK(memcmp(&a->sigma, &b->sigma, sizeof a->sigma) == 0);
            FUZZ_CHECK(memcmp(a->C, b->C, sizeof a->C + sizeof a->W) == 0);
            FUZZ_CHECK(memcmp(&a->calib, &b->calib, sizeof a->calib) == 0);
        }
        FUZZ_CHECK(out[0].inl.size == 0 ||
                   memcmp(out[0].inl.data, out[1].inl.data, out[0].inl.size) == 0);
        FUZZ_CHECK(out[0].dep.size == 0 ||
                   memcmp(out[0].dep.data, out[1].dep.data, out[0].dep.size) == 0);
        FUZZ_CHECK(out[0].pts.size == 0 ||
                   memcmp(out[0].pts.data, out[1].pts.data, out[0].pts.size) == 0);
    }
    for (c = 0; c < ncalls; c++) {
        fuzz_buf_free(&out[c].res);
        fuzz_buf_free(&out[c].inl);
        fuzz_buf_free(&out[c].dep);
        fuzz_buf_free(&out[c].pts);
    }
    fuzz_buf_free(&wb);
    fuzz_buf_free(&fb);
    free(copy);
    return 0;
}
