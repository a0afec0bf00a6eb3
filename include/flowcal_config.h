/*
 * flowcal_config.h - build-time configuration of flowcal.
 *
 * A build may name its own configuration header with -DFLOWCAL_CONFIG_FILE='"x.h"';
 * it is included first, and every setting below is a default it may override.
 * CMake passes FLOWCAL_REAL_FLOAT or FLOWCAL_REAL_DOUBLE as a PUBLIC definition, so a
 * program compiles against the same real type the library was built with.
 */
#ifndef FLOWCAL_CONFIG_H
#define FLOWCAL_CONFIG_H

#ifdef FLOWCAL_CONFIG_FILE
#include FLOWCAL_CONFIG_FILE
#endif

#if defined(FLOWCAL_REAL_FLOAT) && defined(FLOWCAL_REAL_DOUBLE)
#error "flowcal: define only one of FLOWCAL_REAL_FLOAT and FLOWCAL_REAL_DOUBLE"
#endif
#if !defined(FLOWCAL_REAL_FLOAT) && !defined(FLOWCAL_REAL_DOUBLE)
#define FLOWCAL_REAL_DOUBLE 1
#endif

/* The eigen-solver behind every 9x9 symmetric eigen-problem: 0 = the built-in cyclic
 * Jacobi (portable, default), 1 = LAPACKE ?syevr (hosted builds only). */
#ifndef FLOWCAL_USE_LAPACKE
#define FLOWCAL_USE_LAPACKE 0
#endif

#endif /* FLOWCAL_CONFIG_H */
