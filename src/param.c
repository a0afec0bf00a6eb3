/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * param.c - the refinement's parameters theta = (f, fdot, omega, direction of v) in the
 * coordinates the Levenberg-Marquardt steps take, with pi(C, W) built from theta by
 * eqs. (10)-(11), so the cubic constraint (13) holds by construction: the pair and its
 * derivative, each sample's Jacobian and the 7x7 normal equations summed sample by
 * sample (nothing per sample is stored), their Cholesky factor, the step, and the
 * covariance of the reported quantities. Works in the calibration frame: principal
 * point at the origin, image scale s and time unit tau, where every parameter is O(1).
 * Base: refine.c and uncertainty.c use it; it calls only the kernels.
 */
#include "param.h"
#include "distance.h"
#include "normal_matrix.h"
#include "normalize.h"
#include "pair.h"
#include "stats.h"

#if FLOWCAL_WITH_SELF_CALIBRATION /* the whole file (flowcal_config.h) */

/* The derivative of flowcal_key_to_cw() at k in the direction d (product rule). */
static void key_to_dcw(const flowcal_key *k, const flowcal_key *d, flowcal_cw *cw)
{
    const flowcal_real f = k->f, fd = k->fdot, *o = k->omega, *v = k->v;
    const flowcal_real df = d->f, dfd = d->fdot, *dO = d->omega, *dv = d->v;
    flowcal_real vo = v[0] * o[0] + v[1] * o[1] + v[2] * o[2];
    flowcal_real dvo = dv[0] * o[0] + dv[1] * o[1] + dv[2] * o[2] +
                       v[0] * dO[0] + v[1] * dO[1] + v[2] * dO[2];
    flowcal_real a13 = o[0] * v[2] + v[0] * o[2], a23 = o[1] * v[2] + v[1] * o[2];
    flowcal_real da13 = dO[0] * v[2] + o[0] * dv[2] + dv[0] * o[2] + v[0] * dO[2];
    flowcal_real da23 = dO[1] * v[2] + o[1] * dv[2] + dv[1] * o[2] + v[1] * dO[2];
    cw->c[0] = dO[0] * v[0] + o[0] * dv[0] - dvo;
    cw->c[1] = FLOWCAL_R(0.5) * (dO[0] * v[1] + o[0] * dv[1] + dv[0] * o[1] + v[0] * dO[1]);
    cw->c[2] = FLOWCAL_R(-0.5) * (df * a13 + f * da13 + dfd * v[1] + fd * dv[1]);
    cw->c[3] = dO[1] * v[1] + o[1] * dv[1] - dvo;
    cw->c[4] = FLOWCAL_R(-0.5) * (df * a23 + f * da23 - dfd * v[0] - fd * dv[0]);
    cw->c[5] = FLOWCAL_R(2) * f * df * (o[2] * v[2] - vo) +
               f * f * (dO[2] * v[2] + o[2] * dv[2] - dvo);
    cw->w[0] = -df * v[0] - f * dv[0];
    cw->w[1] = -df * v[1] - f * dv[1];
    cw->w[2] = dv[2];
}

/* Two unit vectors completing v (unit) to an orthonormal basis. */
static void tangents(const flowcal_real v[3], flowcal_real t1[3], flowcal_real t2[3])
{
    flowcal_real a[3] = {0, 0, 0}, n;
    int i = 0;
    if (FLOWCAL_FABS(v[1]) < FLOWCAL_FABS(v[i])) {
        i = 1;
    }
    if (FLOWCAL_FABS(v[2]) < FLOWCAL_FABS(v[i])) {
        i = 2;
    }
    a[i] = 1; /* the axis least parallel to v */
    t1[0] = a[1] * v[2] - a[2] * v[1];
    t1[1] = a[2] * v[0] - a[0] * v[2];
    t1[2] = a[0] * v[1] - a[1] * v[0];
    n = FLOWCAL_SQRT(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
    t1[0] /= n;
    t1[1] /= n;
    t1[2] /= n;
    t2[0] = v[1] * t1[2] - v[2] * t1[1];
    t2[1] = v[2] * t1[0] - v[0] * t1[2];
    t2[2] = v[0] * t1[1] - v[1] * t1[0];
}

/*
 * The LM's coordinates: f, z = fdot / f, a = (f omega1, f omega2, omega3) and the unit
 * epipole u = (-f v1, -f v2, v3) / |.|, the direction of w. In them W and c2, c4, c5 do
 * not depend on f, up to the pair's common scale (c2 = -(a1 u3 - u1 a3 - z u2) / 2,
 * c5 = u1 a1 + u2 a2): along f only C's quadratic terms c0, c1, c3 move, as 1/f^2. In
 * (f, omega, v) a change of f at fixed v moves the epipole in the image, so the cost's
 * valley along f is curved there and Gauss-Newton steps overshoot it; LM then crawls
 * along it with damped steps (n = 1000, 25% outliers: 30 iterations and still moving,
 * against 4 to 12 in these coordinates, which also find the better minimum on real
 * flow).
 */
static void epipole(const flowcal_key *k, flowcal_real u[3])
{
    flowcal_real nu;
    int i;
    u[0] = -k->f * k->v[0];
    u[1] = -k->f * k->v[1];
    u[2] = k->v[2];
    nu = FLOWCAL_SQRT(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    for (i = 0; i < 3; i++) {
        u[i] /= nu;
    }
}

/* dv for a change dp of p = (-u1/f, -u2/f, u3), v = p / |p|. */
static void dv_of(const flowcal_real v[3], flowcal_real np, const flowcal_real dp[3],
                  flowcal_real dv[3])
{
    flowcal_real vd = v[0] * dp[0] + v[1] * dp[1] + v[2] * dp[2];
    int i;
    for (i = 0; i < 3; i++) {
        dv[i] = (dp[i] - vd * v[i]) / np;
    }
}

/* The direction of parameter j (0..FLOWCAL_NP-1) as a change of the key; t1, t2 complete u. */
static void direction(int j, const flowcal_key *k, const flowcal_real u[3],
                      const flowcal_real t1[3], const flowcal_real t2[3], flowcal_key *d)
{
    const flowcal_real f = k->f;
    flowcal_real p[3], np, dp[3] = {0, 0, 0};
    int i, move_v = 0;
    p[0] = -u[0] / f;
    p[1] = -u[1] / f;
    p[2] = u[2];
    np = FLOWCAL_SQRT(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    d->f = 0;
    d->fdot = 0;
    for (i = 0; i < 3; i++) {
        d->omega[i] = 0;
        d->v[i] = 0;
    }
    if (j == 0) {
        d->f = 1;
        d->fdot = k->fdot / f;
        d->omega[0] = -k->omega[0] / f;
        d->omega[1] = -k->omega[1] / f;
        dp[0] = -p[0] / f;
        dp[1] = -p[1] / f;
        move_v = 1;
    } else if (j == 1) {
        d->fdot = 1;
    } else if (j == 2 || j == 3) {
        d->omega[j - 2] = FLOWCAL_R(1) / f;
    } else if (j == 4) {
        d->omega[2] = 1;
    } else {
        const flowcal_real *t = (j == 5) ? t1 : t2;
        dp[0] = -t[0] / f;
        dp[1] = -t[1] / f;
        dp[2] = t[2];
        move_v = 1;
    }
    if (move_v) {
        dv_of(k->v, np, dp, d->v);
    }
}

/* The loss of one distance d and its IRLS weight: least squares (c2 = 0), or Tukey's
 * biweight with c^2 = c2, rho = c^2/6 (1 - (1 - d^2/c^2)^3), weight (1 - d^2/c^2)^2. */
static flowcal_real loss(flowcal_real d2, flowcal_real c2, flowcal_real *weight)
{
    flowcal_real u, q;
    if (!(c2 > 0)) {
        *weight = 1;
        return FLOWCAL_R(0.5) * d2;
    }
    u = d2 / c2;
    if (!(u < 1)) {
        *weight = 0;
        return c2 / FLOWCAL_R(6);
    }
    q = FLOWCAL_R(1) - u;
    *weight = q * q;
    return c2 / FLOWCAL_R(6) * (FLOWCAL_R(1) - q * q * q);
}

void flowcal_param_derivative(const flowcal_key *k, flowcal_model model,
                              flowcal_real D[9 * FLOWCAL_NP], flowcal_dir_ws *w)
{
    int a, b;
    epipole(k, w->u);
    tangents(w->u, w->t1, w->t2);
    for (a = 0; a < FLOWCAL_NP; a++) {
        direction(a, k, w->u, w->t1, w->t2, &w->d);
        key_to_dcw(k, &w->d, &w->dcw);
        for (b = 0; b < 6; b++) {
            D[b * FLOWCAL_NP + a] = flowcal_param_free(model, a) ? w->dcw.c[b] : FLOWCAL_R(0);
        }
        for (b = 0; b < 3; b++) {
            D[(6 + b) * FLOWCAL_NP + a] = flowcal_param_free(model, a) ? w->dcw.w[b] : FLOWCAL_R(0);
        }
    }
}

/* Jp[0..rows-1] . (column c of D), written out (a loop is not unrolled at -O2:
 * n = 1000 +9% instructions); rows is 5, 6 or 9. */
static inline flowcal_real dot_rows(const flowcal_real Jp[9], const flowcal_real *c,
                                    int rows)
{
    const size_t r = FLOWCAL_NP; /* D's row stride */
    flowcal_real s = Jp[0] * c[0] + Jp[1] * c[r] + Jp[2] * c[2 * r] + Jp[3] * c[3 * r] +
                     Jp[4] * c[4 * r];
    if (rows > 5) {
        s += Jp[5] * c[5 * r];
    }
    if (rows > 6) {
        s = s + Jp[6] * c[6 * r] + Jp[7] * c[7 * r] + Jp[8] * c[8 * r];
    }
    return s;
}

/* The derivative J over theta of one sample's distance d = r / |grad r|: over the
 * pair's nine numbers (distance.h), then J = D^T Jp. gr, sq: the gradient and its norm;
 * p: the noise ratio's root kappa and D. */
static void sample_jacobian(const flowcal_real m[2], const flowcal_real md[2],
                            const flowcal_real gr[4], flowcal_real sq, flowcal_real d,
                            const flowcal_problem *p, flowcal_real J[FLOWCAL_NP])
{
    const flowcal_real *D = p->D;
    flowcal_real Jp[9];
    flowcal_distance_dpair(m, md, gr, sq, d, p->kappa, Jp);
    /* J = D^T Jp, the products written out (as a loop over q, the compiler kept its
     * count and a load of the running sum around each: 600 instructions a sample, x86
     * gcc -O2), without those with D's structural zeros (key_to_dcw(): W moves only
     * with f and the epipole; fdot only c2, c4; omega3 not c1, c5; f omega1, f omega2
     * not W). Those entries are exact zeros, and adding x * 0 = 0 changes no sum, so
     * J is the same to the bit: 46 products instead of 63. */
    J[0] = dot_rows(Jp, D + 0, 9);
    J[1] = Jp[2] * D[2 * FLOWCAL_NP + 1] + Jp[4] * D[4 * FLOWCAL_NP + 1];
    J[2] = dot_rows(Jp, D + 2, 6);
    J[3] = dot_rows(Jp, D + 3, 6);
    J[4] = dot_rows(Jp, D + 4, 5);
    J[5] = dot_rows(Jp, D + 5, 9);
    J[6] = dot_rows(Jp, D + 6, 9);
}

/* H's upper triangle += w J J^T, written out: as a loop over b >= a the compiler kept a
 * load, a store and the count around each of the 28 products (x86 gcc -O2: 196
 * instructions a sample); J in locals, so that the stores into H cannot alias it.
 * FLOWCAL_NP is 7 here. */
typedef char flowcal_np_is_7[(FLOWCAL_NP == 7) ? 1 : -1];
static void accumulate_jacobian(flowcal_real H[FLOWCAL_NP * FLOWCAL_NP],
                                const flowcal_real J[FLOWCAL_NP], flowcal_real w)
{
#if defined(__OPTIMIZE_SIZE__)
    flowcal_add_outer(H, J, FLOWCAL_NP, w);
#else
    const flowcal_real j0 = J[0], j1 = J[1], j2 = J[2], j3 = J[3], j4 = J[4], j5 = J[5],
                       j6 = J[6];
    flowcal_real wa;
    wa = w * j0;
    H[0] += wa * j0; H[1] += wa * j1; H[2] += wa * j2;
    H[3] += wa * j3; H[4] += wa * j4; H[5] += wa * j5;
    H[6] += wa * j6;
    wa = w * j1;
    H[8] += wa * j1; H[9] += wa * j2; H[10] += wa * j3;
    H[11] += wa * j4; H[12] += wa * j5; H[13] += wa * j6;
    wa = w * j2;
    H[16] += wa * j2; H[17] += wa * j3; H[18] += wa * j4;
    H[19] += wa * j5; H[20] += wa * j6;
    wa = w * j3;
    H[24] += wa * j3; H[25] += wa * j4; H[26] += wa * j5;
    H[27] += wa * j6;
    wa = w * j4;
    H[32] += wa * j4; H[33] += wa * j5; H[34] += wa * j6;
    wa = w * j5;
    H[40] += wa * j5; H[41] += wa * j6;
    wa = w * j6;
    H[48] += wa * j6;
#endif
}

/* g += w d J and, when Hd is not NULL, Hd += w J^2 (the diagonal of the IRLS weight's
 * H, when H has rho''), written out for the reason accumulate_jacobian() is; (w J[a])
 * first, as accumulate_jacobian() forms it, so that without Hd H's diagonal is Hd to
 * the bit. */
static void add_gradient(flowcal_real g[FLOWCAL_NP], flowcal_real Hd[FLOWCAL_NP],
                         const flowcal_real J[FLOWCAL_NP], flowcal_real w, flowcal_real d)
{
    const flowcal_real w0 = w * J[0], w1 = w * J[1], w2 = w * J[2], w3 = w * J[3],
                       w4 = w * J[4], w5 = w * J[5], w6 = w * J[6];
    g[0] += w0 * d; g[1] += w1 * d; g[2] += w2 * d; g[3] += w3 * d;
    g[4] += w4 * d; g[5] += w5 * d; g[6] += w6 * d;
    if (Hd != NULL) {
        Hd[0] += w0 * J[0]; Hd[1] += w1 * J[1]; Hd[2] += w2 * J[2]; Hd[3] += w3 * J[3];
        Hd[4] += w4 * J[4]; Hd[5] += w5 * J[5]; Hd[6] += w6 * J[6];
    }
}

/*
 * The cost at k and, when H is not NULL, the Gauss-Newton normal equations H, g of
 * the distances d_i = r_i / |grad r_i| (Sampson, eq. 12's residual over its gradient
 * in x, y, kappa u, kappa v). Both r and the gradient are linear in the pair's nine
 * numbers p = (c, w), so the derivative of d over p is (a - d G^T grad / |grad|) /
 * |grad| with a = dr/dp and G = dgrad/dp (about 20 operations), and over theta it is
 * D^T of that, D the 9 x NP derivative of p over theta at k (flowcal_param_derivative(),
 * which the caller runs first: not from here, so that its frame and this one do not
 * stack). Per sample that is a third of differentiating the residual and its gradient
 * along every parameter. (Summing the 9x9 normal matrix over p and forming D^T N D
 * once would halve it again, but in single precision it loses H's weakest direction
 * on exact data.)
 */
flowcal_real flowcal_evaluate(const flowcal_problem *p, const flowcal_key *k,
                              flowcal_real H[FLOWCAL_NP * FLOWCAL_NP],
                              flowcal_real Hd[FLOWCAL_NP], flowcal_real g[FLOWCAL_NP],
                              size_t *used)
{
    flowcal_cw *cw = p->cw;
    flowcal_real cost = 0;
    const flowcal_real kap = p->kappa;
    size_t i, j, cnt = 0;
    int a;
    flowcal_key_to_cw(k, cw);
    if (H != NULL) {
        for (a = 0; a < FLOWCAL_NP * FLOWCAL_NP; a++) {
            H[a] = 0;
        }
        for (a = 0; a < FLOWCAL_NP; a++) {
            g[a] = 0;
            Hd[a] = 0;
        }
    }
    for (j = 0, i = 0; j < p->count; j++, i = flowcal_walk_next(i, p->step, p->n)) {
        flowcal_real m[2], md[2], r, gr[4], gg, sq, d, wgt, rho;
        if (p->use != NULL && (p->use[i] & 1u) == 0) {
            continue;
        }
        flowcal_normalize_point(p->Tc, &p->flow[i], m, md);
        flowcal_residual_grad(cw, kap, m, md, &r, gr);
        gg = gr[0] * gr[0] + gr[1] * gr[1] + gr[2] * gr[2] + gr[3] * gr[3];
        if (!(gg > 0)) {
            continue; /* no distance defined here */
        }
        sq = FLOWCAL_SQRT(gg);
        d = r / sq;
        rho = loss(d * d, p->c2, &wgt);
        cost += rho;
        if (!(wgt > 0)) {
            continue;
        }
        cnt++;
        if (H != NULL) {
            flowcal_real J[FLOWCAL_NP], wh = wgt;
            sample_jacobian(m, md, gr, sq, d, p, J);
            if (p->newton && p->c2 > 0) {
                /* Tukey's rho'' = (1 - u)(1 - 5u), u = d^2 / c^2, not the IRLS weight
                 * (1 - u)^2, which is too large for samples near the cutoff and makes
                 * the steps converge only linearly along the weakest direction
                 * (measured: 30 iterations at n = 10^4, still moving 0.005 sd each,
                 * against 3 to 5 with it). It can be negative, so the damping uses the
                 * IRLS diagonal Hd, and it is used only near the minimum. */
                flowcal_real u = d * d / p->c2;
                wh = (FLOWCAL_R(1) - u) * (FLOWCAL_R(1) - FLOWCAL_R(5) * u);
            }
            add_gradient(g, p->newton ? Hd : NULL, J, wgt, d);
            accumulate_jacobian(H, J, wh);
        }
    }
    if (H != NULL) {
        int b;
        for (a = 0; a < FLOWCAL_NP; a++) {
            for (b = 0; b < a; b++) {
                H[a * FLOWCAL_NP + b] = H[b * FLOWCAL_NP + a];
            }
            if (!p->newton) {
                Hd[a] = H[a * FLOWCAL_NP + a]; /* the same products, summed alike */
            }
        }
    }
    *used = cnt;
    return cost;
}

void flowcal_sample_sums(const flowcal_sample_grad *s, flowcal_real sq, flowcal_real d,
                         const flowcal_problem *p, flowcal_real H[FLOWCAL_NP * FLOWCAL_NP],
                         flowcal_real g[FLOWCAL_NP])
{
    /* J stays local: the sums into H would otherwise reload it after every store
     * (measured +1% instructions per solve on the M4F with it in the workspace) */
    flowcal_real J[FLOWCAL_NP];
    int a;
    sample_jacobian(s->m, s->md, s->gr, sq, d, p, J);
    for (a = 0; a < FLOWCAL_NP; a++) {
        g[a] += J[a] * d;
    }
    accumulate_jacobian(H, J, FLOWCAL_R(1));
}

/* Hd is the Gauss-Newton diagonal (> 0; H's own unless H holds rho''). */
int flowcal_chol7(const flowcal_real H[FLOWCAL_NP * FLOWCAL_NP],
                  const flowcal_real Hd[FLOWCAL_NP], flowcal_model model, flowcal_real lambda,
                  flowcal_real L[FLOWCAL_NP * FLOWCAL_NP])
{
    int i, j, k;
    for (i = 0; i < FLOWCAL_NP * FLOWCAL_NP; i++) {
        L[i] = 0;
    }
    for (i = 0; i < FLOWCAL_NP; i++) {
        if (!flowcal_param_free(model, i)) {
            L[i * FLOWCAL_NP + i] = 1;
            continue;
        }
        for (j = 0; j <= i; j++) {
            flowcal_real s;
            if (!flowcal_param_free(model, j)) {
                continue;
            }
            s = H[i * FLOWCAL_NP + j] + ((i == j) ? lambda * Hd[i] : FLOWCAL_R(0));
            for (k = 0; k < j; k++) {
                s -= L[i * FLOWCAL_NP + k] * L[j * FLOWCAL_NP + k];
            }
            if (i == j) {
                /* For a step, a pivot at rounding level against the diagonal it came
                 * from is a direction the data do not see: damp more. For the
                 * covariance (lambda = 0) any positive pivot counts: a weak direction
                 * then gets the large variance it has, times a residual variance that
                 * is tiny on clean flow (a narrow field of view in single precision
                 * has pivots of 1e-6 of the diagonal and f good to 1e-5). */
                flowcal_real floor = (lambda > 0) ? FLOWCAL_R(64) * FLOWCAL_EPS * Hd[i]
                                                  : FLOWCAL_R(0);
                if (!(s > floor) || !FLOWCAL_ISFINITE(s)) {
                    return 0;
                }
                L[i * FLOWCAL_NP + i] = FLOWCAL_SQRT(s);
            } else {
                L[i * FLOWCAL_NP + j] = s / L[j * FLOWCAL_NP + j];
            }
        }
    }
    return 1;
}

void flowcal_chol7_solve(const flowcal_real L[FLOWCAL_NP * FLOWCAL_NP],
                         flowcal_real x[FLOWCAL_NP])
{
#if defined(__OPTIMIZE_SIZE__)
    flowcal_chol_solve(L, FLOWCAL_NP, x); /* the same loops, one copy */
#else
    int i, k;
    for (i = 0; i < FLOWCAL_NP; i++) {
        for (k = 0; k < i; k++) {
            x[i] -= L[i * FLOWCAL_NP + k] * x[k];
        }
        x[i] /= L[i * FLOWCAL_NP + i];
    }
    for (i = FLOWCAL_NP - 1; i >= 0; i--) {
        for (k = i + 1; k < FLOWCAL_NP; k++) {
            x[i] -= L[k * FLOWCAL_NP + i] * x[k];
        }
        x[i] /= L[i * FLOWCAL_NP + i];
    }
#endif
}

/* The coordinates of direction(); w: the epipole and its tangents. */
int flowcal_param_step(const flowcal_key *k, const flowcal_real x[FLOWCAL_NP],
                       flowcal_model model, flowcal_key *out, flowcal_dir_ws *w)
{
    flowcal_real *u = w->u, *t1 = w->t1, *t2 = w->t2, nv, f, z = k->fdot / k->f, a0, a1;
    int i;
    epipole(k, u);
    tangents(u, t1, t2);
    *out = *k;
    a0 = k->f * k->omega[0];
    a1 = k->f * k->omega[1];
    f = flowcal_param_free(model, 0) ? k->f + x[0] : k->f;
    if (!(f > 0) || !(f <= FLOWCAL_F_MAX) || !FLOWCAL_ISFINITE(f)) {
        return 0;
    }
    if (flowcal_param_free(model, 1)) {
        z += x[1] / k->f;
    }
    out->f = f;
    out->fdot = z * f;
    out->omega[0] = (a0 + x[2]) / f;
    out->omega[1] = (a1 + x[3]) / f;
    out->omega[2] = k->omega[2] + x[4];
    for (i = 0; i < 3; i++) {
        u[i] += x[5] * t1[i] + x[6] * t2[i];
    }
    out->v[0] = -u[0] / f;
    out->v[1] = -u[1] / f;
    out->v[2] = u[2];
    nv = FLOWCAL_SQRT(out->v[0] * out->v[0] + out->v[1] * out->v[1] + out->v[2] * out->v[2]);
    for (i = 0; i < 3; i++) {
        out->v[i] /= nv;
    }
    /* keep v's sign: the hemisphere of the key it came from */
    if (out->v[0] * k->v[0] + out->v[1] * k->v[1] + out->v[2] * k->v[2] < 0) {
        for (i = 0; i < 3; i++) {
            out->v[i] = -out->v[i];
        }
    }
    return FLOWCAL_ISFINITE(out->fdot);
}

/* sd = sqrt of G[.][q]^T cov G[.][q]: the coordinates of the refinement are not the
 * reported quantities. w: the vectors. */
void flowcal_param_covariance(const flowcal_real L[FLOWCAL_NP * FLOWCAL_NP],
                              flowcal_model model, flowcal_real s2, const flowcal_key *k,
                              flowcal_real cov[FLOWCAL_NP * FLOWCAL_NP],
                              flowcal_real G[FLOWCAL_NP][FLOWCAL_NP], flowcal_dir_ws *w)
{
    flowcal_real *u = w->u, *t1 = w->t1, *t2 = w->t2, *s1 = w->s1, *s2v = w->s2;
    flowcal_real *e = w->e;
    flowcal_key *d = &w->d;
    int a, i;
    for (a = 0; a < FLOWCAL_NP; a++) {
        for (i = 0; i < FLOWCAL_NP; i++) {
            e[i] = (i == a) ? FLOWCAL_R(1) : FLOWCAL_R(0);
        }
        if (L != NULL && flowcal_param_free(model, a)) {
            flowcal_chol7_solve(L, e);
        }
        for (i = 0; i < FLOWCAL_NP; i++) {
            cov[i * FLOWCAL_NP + a] = (L != NULL && flowcal_param_free(model, a) &&
                                       flowcal_param_free(model, i))
                                          ? s2 * e[i]
                                          : FLOWCAL_R(0);
        }
    }
    epipole(k, u);
    tangents(u, t1, t2);
    tangents(k->v, s1, s2v);
    for (a = 0; a < FLOWCAL_NP; a++) {
        direction(a, k, u, t1, t2, d);
        G[a][0] = d->f;
        G[a][1] = d->fdot;
        G[a][2] = d->omega[0];
        G[a][3] = d->omega[1];
        G[a][4] = d->omega[2];
        G[a][5] = d->v[0] * s1[0] + d->v[1] * s1[1] + d->v[2] * s1[2];
        G[a][6] = d->v[0] * s2v[0] + d->v[1] * s2v[1] + d->v[2] * s2v[2];
    }
}

#endif /* FLOWCAL_WITH_SELF_CALIBRATION */
