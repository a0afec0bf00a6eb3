/*
 * flowcal_port.h - what differs between targets: the math functions of the real type
 * and the literal macro that keeps float code in float (-Wdouble-promotion).
 * A port may predefine any FLOWCAL_* macro here, e.g. to map sqrt onto an intrinsic.
 */
#ifndef FLOWCAL_PORT_H
#define FLOWCAL_PORT_H

#include <float.h>
#include <math.h>

#include "flowcal.h"

/* A real literal: FLOWCAL_R(0.5) is 0.5f in the float build, so no expression ever
 * promotes to double on a single-precision FPU. */
#define FLOWCAL_R(x) ((flowcal_real)(x))

#if defined(FLOWCAL_REAL_FLOAT)
#ifndef FLOWCAL_SQRT
#define FLOWCAL_SQRT sqrtf
#endif
#define FLOWCAL_FABS fabsf
#define FLOWCAL_CBRT cbrtf
#define FLOWCAL_COS cosf
#define FLOWCAL_ACOS acosf
#define FLOWCAL_LOG logf
#define FLOWCAL_CEIL ceilf
#define FLOWCAL_EPS FLT_EPSILON
#define FLOWCAL_REAL_MAX FLT_MAX
#else
#ifndef FLOWCAL_SQRT
#define FLOWCAL_SQRT sqrt
#endif
#define FLOWCAL_FABS fabs
#define FLOWCAL_CBRT cbrt
#define FLOWCAL_COS cos
#define FLOWCAL_ACOS acos
#define FLOWCAL_LOG log
#define FLOWCAL_CEIL ceil
#define FLOWCAL_EPS DBL_EPSILON
#define FLOWCAL_REAL_MAX DBL_MAX
#endif

/* isfinite() is type-generic in C99. */
#define FLOWCAL_ISFINITE(x) (isfinite(x))

#endif /* FLOWCAL_PORT_H */
