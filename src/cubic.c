/*
 * cubic.c - real roots of a cubic, in closed form: the seven-point estimator (§7.1)
 * meets eq. (13) as a cubic in the mixing parameter of its two null vectors.
 * Trigonometric form for three real roots, sign-safe Cardano for one, the quadratic
 * (plus Vieta for the far root) when the leading coefficient is tiny, then a bounded
 * Newton polish on the original coefficients.
 */
#include "flowcal_internal.h"

#define PI_3 FLOWCAL_R(1.04719755119659774615) /* pi / 3 */

static flowcal_real amax(flowcal_real a, flowcal_real b)
{
    a = FLOWCAL_FABS(a);
    b = FLOWCAL_FABS(b);
    return a > b ? a : b;
}

/* Real roots of b x^2 + c x + d, without cancellation. */
static int quadratic(flowcal_real b, flowcal_real c, flowcal_real d, flowcal_real r[2])
{
    flowcal_real disc, q, sc;
    if (b == 0) {
        if (c == 0) {
            return 0;
        }
        r[0] = -d / c;
        return 1;
    }
    disc = c * c - FLOWCAL_R(4) * b * d;
    sc = c * c + FLOWCAL_FABS(FLOWCAL_R(4) * b * d);
    if (disc < 0) {
        /* A double root rounds to either sign of disc; within rounding, keep it. */
        if (disc < -FLOWCAL_R(16) * FLOWCAL_EPS * sc) {
            return 0;
        }
        disc = 0;
    }
    q = -FLOWCAL_R(0.5) * (c + (c < 0 ? -FLOWCAL_SQRT(disc) : FLOWCAL_SQRT(disc)));
    if (q == 0) {
        r[0] = r[1] = 0; /* c = 0 and disc = 0: then d = 0 too */
        return 2;
    }
    r[0] = q / b;
    r[1] = d / q;
    return 2;
}

/* Roots of the monic x^3 + B x^2 + C x + D via the depressed t^3 + p t + q. */
static int monic(flowcal_real B, flowcal_real C, flowcal_real D, flowcal_real r[3])
{
    const flowcal_real third = FLOWCAL_R(1) / FLOWCAL_R(3);
    flowcal_real sh = B * third;
    flowcal_real p = C - B * sh;
    flowcal_real q = (FLOWCAL_R(2) * sh * sh - C) * sh + D;
    flowcal_real hq = FLOWCAL_R(0.5) * q, tp = p * third;
    flowcal_real q2 = hq * hq, p3 = tp * tp * tp;
    flowcal_real disc = q2 + p3;
    /* What rounding in p and q alone can make of disc: a double or triple root leaves
     * disc at zero to within this, of either sign. */
    flowcal_real ash = FLOWCAL_FABS(sh);
    flowcal_real q_err = FLOWCAL_R(4) * FLOWCAL_EPS *
        (FLOWCAL_R(2) * ash * ash * ash + FLOWCAL_FABS(C) * ash + FLOWCAL_FABS(D));
    flowcal_real p_err = FLOWCAL_R(4) * FLOWCAL_EPS * (FLOWCAL_FABS(C) + FLOWCAL_FABS(B) * ash);
    flowcal_real disc_err = FLOWCAL_R(32) * FLOWCAL_EPS * (q2 + FLOWCAL_FABS(p3)) +
                            FLOWCAL_FABS(hq) * q_err + tp * tp * p_err + q_err * q_err;

    if (FLOWCAL_FABS(disc) <= disc_err) {
        /* A double (or triple) root: disc = 0 to rounding. */
        flowcal_real u = FLOWCAL_CBRT(-hq);
        r[0] = FLOWCAL_R(2) * u - sh;
        r[1] = -u - sh;
        r[2] = -u - sh;
        return 3;
    }
    if (disc > 0) {
        /* One real root. A takes the sign of -q so that A + p/(-3A) never cancels. */
        flowcal_real A = FLOWCAL_CBRT(FLOWCAL_FABS(hq) + FLOWCAL_SQRT(disc));
        if (hq > 0) {
            A = -A;
        }
        r[0] = (A != 0 ? A - tp / A : 0) - sh;
        return 1;
    }
    {
        /* Three real roots (p < 0): t = 2 sqrt(-p/3) cos(phi/3 - 2 pi k/3). */
        flowcal_real s = FLOWCAL_SQRT(-tp);
        flowcal_real arg = -hq / (s * s * s);
        flowcal_real phi;
        arg = arg > 1 ? FLOWCAL_R(1) : (arg < -1 ? FLOWCAL_R(-1) : arg);
        phi = FLOWCAL_ACOS(arg) * third;
        r[0] = FLOWCAL_R(2) * s * FLOWCAL_COS(phi) - sh;
        r[1] = FLOWCAL_R(2) * s * FLOWCAL_COS(phi - FLOWCAL_R(2) * PI_3) - sh;
        r[2] = FLOWCAL_R(2) * s * FLOWCAL_COS(phi + FLOWCAL_R(2) * PI_3) - sh;
        return 3;
    }
}

static flowcal_real polish(flowcal_real a, flowcal_real b, flowcal_real c,
                           flowcal_real d, flowcal_real x)
{
    flowcal_real fx = ((a * x + b) * x + c) * x + d;
    int it;
    /* Newton, at most 4 steps, each kept only if it shrinks |p(x)|. */
    for (it = 0; it < 4 && fx != 0; it++) {
        flowcal_real df = (FLOWCAL_R(3) * a * x + FLOWCAL_R(2) * b) * x + c;
        flowcal_real xn, fn;
        if (df == 0) {
            break;
        }
        xn = x - fx / df;
        fn = ((a * xn + b) * xn + c) * xn + d;
        if (!(FLOWCAL_FABS(fn) < FLOWCAL_FABS(fx))) {
            break;
        }
        x = xn;
        fx = fn;
    }
    return x;
}

int flowcal_cubic_roots(flowcal_real a, flowcal_real b, flowcal_real c, flowcal_real d,
                        flowcal_real roots[3])
{
    flowcal_real scale = amax(amax(a, b), amax(c, d)), r[3], sigma = 1;
    int n = 0, i;
    if (!(scale > 0) || !FLOWCAL_ISFINITE(scale)) {
        return 0;
    }
    a /= scale;
    b /= scale;
    c /= scale;
    d /= scale;
    if (d == 0) {
        r[n++] = 0; /* x (a x^2 + b x + c) */
        n += quadratic(a, b, c, &r[1]);
    } else if (FLOWCAL_FABS(a) <= FLOWCAL_EPS * FLOWCAL_EPS * FLOWCAL_EPS) {
        n = quadratic(b, c, d, r); /* a is zero to any precision we have */
    } else {
        /* x = sigma y with sigma^3 = |d / a|, the geometric mean of the roots' sizes:
         * then |a'| = |d'| and only a real spread of the roots can make a' small. */
        sigma = FLOWCAL_CBRT(FLOWCAL_FABS(d) / FLOWCAL_FABS(a));
        a = (a < 0 ? -FLOWCAL_FABS(d) : FLOWCAL_FABS(d));
        b *= sigma * sigma;
        c *= sigma;
        scale = amax(amax(a, b), amax(c, d));
        a /= scale;
        b /= scale;
        c /= scale;
        d /= scale;
        if (FLOWCAL_FABS(a) <= FLOWCAL_CBRT(FLOWCAL_EPS) * amax(amax(b, c), d)) {
            /* Roots of very different sizes (ratio beyond about eps^-1/2, where the
             * discriminant of the monic form drowns in rounding). Small roots solve
             * b x^2 + c x + d ~ 0 (the a x^3 term is negligible there), large ones
             * a x^2 + b x + c ~ 0 (d is): up to four candidates, polished and kept only
             * if they are roots of the whole cubic, each once. This covers one far root,
             * two (b ~ 0), and a far complex pair (no real far candidate). */
            flowcal_real cand[4];
            int nc = quadratic(b, c, d, cand);
            nc += quadratic(a, b, c, &cand[nc]);
            for (i = 0; i < nc && n < 3; i++) {
                flowcal_real x = polish(a, b, c, d, cand[i]), ax = FLOWCAL_FABS(x);
                flowcal_real fx = ((a * x + b) * x + c) * x + d;
                flowcal_real terms = ((FLOWCAL_FABS(a) * ax + FLOWCAL_FABS(b)) * ax +
                                      FLOWCAL_FABS(c)) * ax + FLOWCAL_FABS(d);
                int dup = 0, j;
                if (!(FLOWCAL_FABS(fx) <= FLOWCAL_R(1e3) * FLOWCAL_EPS * terms)) {
                    continue;
                }
                for (j = 0; j < n; j++) {
                    flowcal_real big = amax(x, r[j]);
                    dup |= FLOWCAL_FABS(x - r[j]) <= FLOWCAL_R(1e3) * FLOWCAL_EPS * big;
                }
                if (!dup) {
                    r[n++] = x;
                }
            }
        } else {
            n = monic(b / a, c / a, d / a, r);
        }
    }
    for (i = 0; i < n; i++) {
        r[i] = polish(a, b, c, d, r[i]) * sigma;
    }
    for (i = 1; i < n; i++) { /* ascending */
        flowcal_real key = r[i];
        int j = i - 1;
        while (j >= 0 && r[j] > key) {
            r[j + 1] = r[j];
            j--;
        }
        r[j + 1] = key;
    }
    for (i = 0; i < n; i++) {
        roots[i] = r[i];
    }
    return n;
}
