/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * flowcal_internal.h - the types that the stages of the pipeline pass between them.
 * Not installed. Each stage's functions are declared in the header beside its .c file,
 * so that a file's includes say which stages it uses. solve.c joins the stages, and
 * data flow one way:
 *   [rolling_shutter] -> normalize -> lmeds (seven_point, cubic, constraint) ->
 *   irls (normal_matrix, jacobi) -> seed (calibrate) -> starts (refine) ->
 *   model (refine, uncertainty) -> reconstruct
 * The base files (pair, normalize, stats, distance, normal_matrix, jacobi, cubic,
 * constraint, seven_point, param) call nothing but each other
 * (tests/check_structure.py checks it).
 */
#ifndef FLOWCAL_INTERNAL_H
#define FLOWCAL_INTERNAL_H

#include "flowcal.h"
#include "flowcal_port.h"

/* sqrt 2 and 1/sqrt 2: the 9-vector's off-diagonal factors, Hartley's mean distance
 * and the median speed of the normalisation. */
#define FLOWCAL_SQRT2 FLOWCAL_R(1.41421356237309504880)
#define FLOWCAL_RSQRT2 FLOWCAL_R(0.70710678118654752440)

/*
 * pi(C, W) in the paper's coordinates (§4): c = (c11, c12, c13, c22, c23, c33) of the
 * symmetric C and w = (w1, w2, w3) with W = hat(w), i.e. W[0][1] = -w3, W[0][2] = w2,
 * W[1][2] = -w1 (docs/method.md). "Normalised" means ||C||^2 + ||W||^2 = 1 (Frobenius,
 * §7), which is the Euclidean norm of the 9-vector of flowcal_cw_to_vec() (pair.h).
 */
typedef struct flowcal_cw {
    flowcal_real c[6];
    flowcal_real w[3];
} flowcal_cw;

/* The key parameters f, fdot, omega, v of a pair in the paper's frame (§5). */
typedef struct flowcal_key {
    flowcal_real f, fdot, omega[3], v[3];
} flowcal_key;

/* A frame of image coordinates, m' = s (m - (mx, my)), mdot' = s tau mdot: the
 * normalised one of normalize.c (mean |m'| = sqrt 2, median |mdot'| = sqrt 2), or the
 * calibration frame, the same scale centred on the principal point. */
typedef struct flowcal_norm {
    flowcal_real mx, my;  /* centre, pixels */
    flowcal_real s;       /* 1/pixels */
    flowcal_real tau;     /* time scale: normalised time = time / tau */
} flowcal_norm;

/* Weighting of a residual (§7.4 and docs/method.md; distance.h). */
typedef enum flowcal_weighting {
    FLOWCAL_W_NONE = 0,     /* algebraic: weight 1 (J1) */
    FLOWCAL_W_SAMPSON = 1,  /* gradient over x, y, u, v with kappa^2 on u, v */
    FLOWCAL_W_PAPER = 2     /* the delta of §7.4: gradient over all of m and mdot */
} flowcal_weighting;

/* The stages' arrays, each stage's struct in its header. solve.c carves them from the
 * caller's workspace, stages that run one after the other sharing memory, so that
 * flowcal_solve()'s stack holds no arrays: a stage reaches its own through the
 * context. Only flowcal_real members, so that the size is FLOWCAL_WORKSPACE_SCRATCH_REALS
 * reals without padding. */
typedef struct flowcal_fit_ws flowcal_fit_ws;       /* irls.h */
typedef struct flowcal_lmeds_ws flowcal_lmeds_ws;   /* lmeds.h */
typedef struct flowcal_seed_ws flowcal_seed_ws;     /* seed.h */
typedef struct flowcal_refine_ws flowcal_refine_ws; /* refine.h */
typedef struct flowcal_ego_ws flowcal_ego_ws;       /* egomotion.h */

/*
 * One refinement's problem in the calibration frame (refine.h, uncertainty.h): the
 * samples and the mask of those in use (bit 0; all when NULL), the frame, the square
 * root of the noise ratio squared there, Tukey's c^2 (0: least squares), the model, the
 * tolerance and the step limit; what the refinement reports; and how the pass over the
 * samples runs (param.h's flowcal_evaluate()): the first count of the walk by step,
 * Newton's Hessian or the IRLS weight's, the pair and its derivative at the key.
 */
typedef struct flowcal_problem {
    const flowcal_flow *flow;
    const uint8_t *use;
    const flowcal_norm *Tc;
    flowcal_real *D;          /* the 9 x 7 derivative of the pair at the key */
    flowcal_cw *cw;           /* the pair at the key */
    size_t n;
    size_t count, step;       /* the samples of a pass: the first count of the walk */
    size_t used;              /* out: the samples with a positive weight there */
    uint32_t max_iterations;
    uint32_t iterations;      /* out: the steps taken */
    int newton;               /* H with Tukey's rho'' rather than the IRLS weight */
    flowcal_model model;
    flowcal_real kappa, c2;
    flowcal_real tol;
    flowcal_real cost;        /* out: the final sum of rho */
    flowcal_real cov_f_fdot;  /* out, with sd: the covariance of f and fdot (sd's) */
    flowcal_real var_fdot_h;  /* out, with sd: fdot's variance from s^2 H^-1 alone */
} flowcal_problem;

/*
 * What the stages share, passed first to each (as littlefs passes lfs_t): the samples
 * and how the fits see them (the normalisation, the distance and the noise ratio
 * squared in its units), the options (a copy whose model AUTO changes), the
 * eigen-solver's FLOWCAL_EIGEN_WORKSPACE bytes (may be NULL for Jacobi), the per-sample
 * arrays and the stages' arrays; the refinement in the calibration frame (the frame,
 * the problem, the answer and its standard deviations, what the winning start left
 * for AUTO's tests); the status of the last stage. In the workspace: none of it sits
 * in a frame under the stages. Pointers and counts first, reals after, so that an ABI
 * whose reals are aligned to 8 and pointers to 4 (Cortex-M7, double) pads least:
 * solve.c's size check bounds the padding.
 */
typedef struct flowcal_ctx {
    const flowcal_flow *flow; /* n samples */
    flowcal_options *opt;
    void *eig_work;
    flowcal_real *scratch;    /* n reals */
    uint8_t *mask;            /* n bytes: the inliers */
    flowcal_fit_ws *fit_ws;
    flowcal_lmeds_ws *lmeds_ws;
    flowcal_seed_ws *seed_ws;
    flowcal_refine_ws *refine_ws;
    flowcal_ego_ws *ego_ws;
    size_t n;
    size_t used_lm;           /* the samples the winning start keeps within its cutoff */
    uint32_t refine_it;       /* Levenberg-Marquardt steps, all refinements */
    int auto_model;           /* 1: the caller asked for FLOWCAL_MODEL_AUTO; 2: for
                                 FLOWCAL_MODEL_FIXED_FOCAL, AUTO's choice forced */
    flowcal_status st;        /* the last stage's */
    flowcal_weighting wt;
    flowcal_real kappa2;      /* the noise ratio squared in T */
    flowcal_norm T;
    flowcal_norm Tc;          /* the calibration frame (seed.h) */
    flowcal_real ks2;         /* the noise ratio squared in Tc */
    flowcal_problem ra;       /* the refinements' problem */
    flowcal_key key;          /* the answer */
    flowcal_real sd[7];       /* its standard deviations (uncertainty.h) */
    flowcal_key kz;           /* AUTO: the constant-focal answer */
    flowcal_key k2;           /* the plain start (starts.c) */
    flowcal_cw all, kc;       /* the plain fit; the pair of a key (starts.c) */
    flowcal_real c2_lm;       /* the Tukey refinement's c^2 */
    flowcal_real cost_lm;     /* the winning start's Tukey cost at c2_lm */
    flowcal_real averaged;    /* AUTO: f's variance from the model it did not take */
    flowcal_real doubt;       /* AUTO: the part of f's variance that is its doubt */
} flowcal_ctx;

#endif /* FLOWCAL_INTERNAL_H */
