/*
 * eigen_lapacke.c - the 9x9 symmetric eigen-solve through LAPACKE ?syevr (MRRR), for
 * hosted builds configured with FLOWCAL_EIGENSOLVER=lapacke. Column-major on purpose:
 * the row-major LAPACKE wrappers allocate transposed copies; the matrix is symmetric,
 * so column-major reads it as it is, and the eigenvectors come out as our rows.
 * The work arrays are fixed by n = 9 (lwork = 26 n, liwork = 10 n, LAPACK's minimum)
 * and live on the stack (about 3 KB), so nothing allocates; this backend is not for
 * the targets whose stack is counted in FOOTPRINT.md.
 */
#include "flowcal_internal.h"

#if FLOWCAL_USE_LAPACKE
#include <lapacke.h>

#define N 9
#define LWORK (26 * N)
#define LIWORK (10 * N)

flowcal_status flowcal_eigen9(const flowcal_real A[81], flowcal_real eval[9],
                              flowcal_real evec[81])
{
    /* dsyevr in both real types: ssyevr's eigenvectors are accurate to eps ||A|| in
     * absolute terms, which for the smallest eigenpair of a normal matrix is no accuracy
     * at all (measured: 90% focal error on noise-free flow in the float build). Jacobi
     * keeps it relative; on a hosted machine, double is the cheaper remedy. */
    double a[N * N], w[N], z[N * N], work[LWORK], abstol = 0;
    lapack_int iwork[LIWORK], isuppz[2 * N], m = 0, info;
    int i;
    for (i = 0; i < N * N; i++) {
        if (!FLOWCAL_ISFINITE(A[i])) {
            return FLOWCAL_ERR_NONFINITE;
        }
        a[i] = (double)A[i]; /* dsyevr overwrites its input */
    }
    info = LAPACKE_dsyevr_work(LAPACK_COL_MAJOR, 'V', 'A', 'U', N, a, N, 0, 0, 0, 0, abstol,
                               &m, w, z, N, isuppz, work, LWORK, iwork, LIWORK);
    if (info != 0 || m != N) {
        return FLOWCAL_ERR_NO_CONVERGENCE;
    }
    for (i = 0; i < N; i++) {
        eval[i] = (flowcal_real)w[i];
    }
    for (i = 0; i < N * N; i++) {
        evec[i] = (flowcal_real)z[i]; /* column k of z is eigenvector k: our row k */
    }
    return FLOWCAL_OK;
}
#else
/* ISO C forbids an empty translation unit. */
typedef int flowcal_eigen_lapacke_unused;
#endif
