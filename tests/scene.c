#include "scene.h"

#include <math.h>

static uint64_t splitmix(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

double scene_uniform(uint64_t *state)
{
    return (double)(splitmix(state) >> 11) * (1.0 / 9007199254740992.0);
}

double scene_normal(uint64_t *state)
{
    double u1 = scene_uniform(state), u2 = scene_uniform(state);
    if (u1 < 1e-300) {
        u1 = 1e-300;
    }
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

static void unit_random(uint64_t *st, double out[3])
{
    double n;
    do {
        out[0] = scene_normal(st);
        out[1] = scene_normal(st);
        out[2] = scene_normal(st);
        n = sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2]);
    } while (n < 1e-3);
    out[0] /= n;
    out[1] /= n;
    out[2] /= n;
}

void scene_random(scene *s, uint64_t seed, double fmin, double fmax, double flow_px)
{
    uint64_t st = seed * 0x2545F4914F6CDD1Dull + 7u;
    double w[3], t[3], lat, ang, speed;
    int i;
    s->width = 640;
    s->height = 480;
    s->f = fmin + (fmax - fmin) * scene_uniform(&st);
    s->fdot = (scene_uniform(&st) < 0.5 ? -0.01 : 0.01) * s->f;
    /* principal point away from the image centre by 20..60 px */
    s->cx = 320 + (scene_uniform(&st) < 0.5 ? -1 : 1) * (20 + 40 * scene_uniform(&st));
    s->cy = 240 + (scene_uniform(&st) < 0.5 ? -1 : 1) * (20 + 40 * scene_uniform(&st));
    s->zmin = 2;
    s->zmax = 6;
    /* translation: forward component plus a lateral one of 30..100% of it */
    lat = 0.3 + 0.7 * scene_uniform(&st);
    ang = 6.283185307179586 * scene_uniform(&st);
    t[0] = lat * cos(ang);
    t[1] = lat * sin(ang);
    t[2] = (scene_uniform(&st) < 0.5 ? -1.0 : 1.0);
    unit_random(&st, w);
    /* Speeds such that rotation and translation contribute comparable flow. */
    speed = flow_px * 4.0 / (s->f * sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]) * 0.8);
    ang = 0.5 * flow_px / s->f;
    for (i = 0; i < 3; i++) {
        s->v[i] = speed * t[i];
        s->omega[i] = ang * w[i];
    }
    s->noise_pos = 0;
    s->noise_vel = 0;
    s->outlier_frac = 0;
    s->outlier_speed = 4 * flow_px;
    s->planar = 0;
    s->collinear = 0;
    s->seed = seed;
}

void scene_flow(const scene *s, size_t n, flowcal_flow *flow, double *depth,
                uint8_t *outlier)
{
    uint64_t st = s->seed ^ 0xD1B54A32D192ED03ull;
    double vn = sqrt(s->v[0] * s->v[0] + s->v[1] * s->v[1] + s->v[2] * s->v[2]);
    size_t i, n_out = (size_t)floor(s->outlier_frac * (double)n + 0.5);
    for (i = 0; i < n; i++) {
        double x = s->width * scene_uniform(&st), y = s->height * scene_uniform(&st);
        double Z = s->zmin + (s->zmax - s->zmin) * scene_uniform(&st), X, Y;
        if (s->collinear) {
            y = 0.5 * x + 60;
        }
        if (s->planar) {
            Z = 1.0 / (0.25 + 0.1 * (x - s->cx) / s->f - 0.05 * (y - s->cy) / s->f);
        }
        X = Z * (x - s->cx) / s->f;
        Y = Z * (y - s->cy) / s->f;
        const double *w = s->omega, *v = s->v;
        /* Xdot = -omega x X - v */
        double Xd = -(w[1] * Z - w[2] * Y) - v[0];
        double Yd = -(w[2] * X - w[0] * Z) - v[1];
        double Zd = -(w[0] * Y - w[1] * X) - v[2];
        double u = s->fdot * X / Z + s->f * (Xd * Z - X * Zd) / (Z * Z);
        double vv = s->fdot * Y / Z + s->f * (Yd * Z - Y * Zd) / (Z * Z);
        int is_out = i < n_out;
        if (is_out) {
            double a = 6.283185307179586 * scene_uniform(&st);
            double r = s->outlier_speed * (0.5 + scene_uniform(&st));
            u = r * cos(a);
            vv = r * sin(a);
        }
        flow[i].x = (flowcal_real)(x + s->noise_pos * scene_normal(&st));
        flow[i].y = (flowcal_real)(y + s->noise_pos * scene_normal(&st));
        flow[i].u = (flowcal_real)(u + s->noise_vel * scene_normal(&st));
        flow[i].v = (flowcal_real)(vv + s->noise_vel * scene_normal(&st));
        if (depth != NULL) {
            depth[i] = Z / vn;
        }
        if (outlier != NULL) {
            outlier[i] = (uint8_t)is_out;
        }
    }
}

/* The field of scene_add_correlated() at (x, y), before scaling. (c and a not const:
 * C99 does not convert double (*)[2] to const double (*)[2], and -pedantic says so.) */
static void bump_field(double c[][2], double a[][2], int bumps, double len,
                       double x, double y, double out[2])
{
    int k;
    out[0] = 0;
    out[1] = 0;
    for (k = 0; k < bumps; k++) {
        double dx = x - c[k][0], dy = y - c[k][1];
        double e = exp(-(dx * dx + dy * dy) / (2 * len * len));
        out[0] += e * a[k][0];
        out[1] += e * a[k][1];
    }
}

void scene_add_correlated(const scene *s, size_t n, flowcal_flow *flow, double rms,
                          double length, uint64_t seed)
{
    enum { BUMPS = 12 };
    double c[BUMPS][2], a[BUMPS][2], ss = 0, scale;
    uint64_t st = seed * 0x9E3779B97F4A7C15ull + 11u;
    size_t i;
    int k;
    for (k = 0; k < BUMPS; k++) {
        c[k][0] = s->width * scene_uniform(&st);
        c[k][1] = s->height * scene_uniform(&st);
        a[k][0] = scene_normal(&st);
        a[k][1] = scene_normal(&st);
    }
    for (i = 0; i < n; i++) {
        double e[2];
        bump_field(c, a, BUMPS, length, (double)flow[i].x, (double)flow[i].y, e);
        ss += e[0] * e[0] + e[1] * e[1];
    }
    if (!(ss > 0) || n == 0) {
        return;
    }
    scale = rms / sqrt(ss / (double)n);
    for (i = 0; i < n; i++) {
        double e[2];
        bump_field(c, a, BUMPS, length, (double)flow[i].x, (double)flow[i].y, e);
        flow[i].u = (flowcal_real)((double)flow[i].u + scale * e[0]);
        flow[i].v = (flowcal_real)((double)flow[i].v + scale * e[1]);
    }
}

double rel_err(double est, double truth)
{
    return fabs(est - truth) / fabs(truth);
}

double vec_err(const flowcal_real *est, const double *truth)
{
    double d = 0, t = 0;
    int i;
    for (i = 0; i < 3; i++) {
        d += ((double)est[i] - truth[i]) * ((double)est[i] - truth[i]);
        t += truth[i] * truth[i];
    }
    return sqrt(d / t);
}

double dir_err(const flowcal_real *est, const double *truth)
{
    double ne = 0, nt = 0, d = 0;
    int i;
    for (i = 0; i < 3; i++) {
        ne += (double)est[i] * (double)est[i];
        nt += truth[i] * truth[i];
    }
    ne = sqrt(ne);
    nt = sqrt(nt);
    for (i = 0; i < 3; i++) {
        double e = (double)est[i] / ne - truth[i] / nt;
        d += e * e;
    }
    return sqrt(d);
}
