/* A CasADi-generated function h(t, y, p) evaluated at many rows: out[r] = h(t[r], Y[r], p).
 *
 * fodesign.fde.compiled_build.row_function compiles it with -DFDE_H=<name>; the simulator uses
 * it for the inputs u of (9) on the saved rows of a compiled run that emitted none (a thinned
 * run that blew up; the loop emits them otherwise). It is the same CasADi graph as the SX
 * virtual machine evaluates, so the values agree to rounding.
 */
#include <stdlib.h>

#include "loop.h" /* fde_int and the FDE_STATUS_* codes */

int FDE_H(const double **arg, double **res, fde_int *iw, double *w, int mem);
int FDE_H_WORK(fde_int *sz_arg, fde_int *sz_res, fde_int *sz_iw, fde_int *sz_w);

/* FDE_STATUS_OK, F_FAILED (h failed at row *fail) or NO_MEMORY (for the work vectors). */
int fde_rows(const double *t, const double *Y, fde_int rows, fde_int dim, const double *p,
             double *out, fde_int k, fde_int *fail) {
    fde_int na = 0, nr = 0, ni = 0, nw = 0, r;
    const double **arg;
    double **res, *w;
    fde_int *iw;
    int status = FDE_STATUS_OK;
    if (FDE_H_WORK(&na, &nr, &ni, &nw)) return FDE_STATUS_NO_MEMORY;
    arg = (const double **)calloc((size_t)(na > 3 ? na : 3), sizeof(double *));
    res = (double **)calloc((size_t)(nr > 1 ? nr : 1), sizeof(double *));
    iw = (fde_int *)calloc((size_t)(ni > 0 ? ni : 1), sizeof(fde_int));
    w = (double *)calloc((size_t)(nw > 0 ? nw : 1), sizeof(double));
    if (!(arg && res && iw && w)) status = FDE_STATUS_NO_MEMORY;
    for (r = 0; r < rows && !status; ++r) {
        arg[0] = t + r;
        arg[1] = Y + r * dim;
        arg[2] = p;
        res[0] = out + r * k;
        if (FDE_H(arg, res, iw, w, 0)) {
            *fail = r;
            status = FDE_STATUS_F_FAILED;
        }
    }
    free(arg);
    free(res);
    free(iw);
    free(w);
    return status;
}
