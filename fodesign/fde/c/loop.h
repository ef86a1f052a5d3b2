/* The ABI between c/loop.c and fodesign/fde/compiled_loop.py: the status codes (Python reads
 * the FDE_STATUS_* lines of this file, so both sides share one table), the data struct (its
 * ctypes mirror is checked against fde_data_size() when a library is loaded) and the entry
 * points. */
#ifndef FDE_LOOP_H
#define FDE_LOOP_H

#define FDE_STATUS_OK 0          /* the steps ran */
#define FDE_STATUS_NONFINITE 1   /* y became non-finite (fail_m, fail_j, fail_v say where) */
#define FDE_STATUS_BOUND 2       /* |y_j| exceeded the bound */
#define FDE_STATUS_F_FAILED 3    /* the CasADi f returned an error */
#define FDE_STATUS_G_FAILED 4    /* the CasADi g returned an error (or none was compiled) */
#define FDE_STATUS_NO_MEMORY 5   /* a work vector could not be allocated */

typedef long long fde_int;

/* Field order mirrors fodesign/fde/compiled_loop.py (_Data). */
typedef struct fde_data {
    fde_int dim, K, B, KZ, n_runs, correctors;
    const fde_int *runs;          /* (n_runs, 3): start, stop, order index */
    const double *W;              /* (n_orders, 2B, 2, KZ): lag weights per phase m mod 2B */
    const double *st;             /* (n_orders, st_stride): f_0's start weight, step m0 + r */
    fde_int st_stride;
    double *Z;                    /* (KZ, dim): modes H, ring R (2B), y0, f0 */
    const double *qB;             /* (K): q_l^B */
    const double *E;              /* (K, B): q_l^(B-1-i) */
    const double *a0;             /* (dim): corrector weight of f_m */
    double h, bound;
    /* discrete delays (nd = 0: none) */
    fde_int nd, nr;
    const fde_int *dsel;          /* (nd): delayed components */
    double *Yr;                   /* (nr, nd): ring, grid row m at m mod nr */
    const fde_int *dfi;           /* (rows, 4, nd): flat indices into Yr */
    const double *dw;             /* (rows, 4, nd) */
    const unsigned char *dearly;  /* (rows, nd): t - d <= 0 */
    const unsigned char *dzero;   /* (rows, nd): d = 0 */
    const double *y0d;            /* (nd) */
    /* distributed delays (nw = 0: none) */
    fde_int nw;
    const fde_int *wsel;          /* (nw) */
    double *Gc, *gv;              /* (nr, nw): running integral G and g of each row */
    const fde_int *wfi;           /* (rows, 4, nw): flat indices into Gc */
    const double *ww;             /* (rows, 4, nw) */
    const unsigned char *wearly;  /* (rows, nw): t - tau < 0 */
    const unsigned char *wzero;   /* (rows, nw): tau = 0 */
    const double *ws;             /* (rows, nw): s = t - tau */
    const double *g0w;            /* (nw): g(y0) */
    /* output */
    double *Yout;                 /* (out_rows, dim) */
    fde_int every, n_steps, out_rows;
    double *last, *fmax;          /* (dim) */
    double *work;                 /* (8 dim): scratch */
    double *Yobs;                 /* (m1 - m0, dim): every step of the call, or NULL */
    /* results */
    fde_int fail_m, fail_j, f_evals, g_evals;
    double fail_v;
    const double *params;         /* (np): f's parameter input p, the run's numbers */
    /* emitted outputs (n_emit = 0: none): f's second output at the final evaluation of each
     * stored step, in the rows of Yout (a by-product of the evaluation the loop makes anyway) */
    fde_int n_emit;
    double *Eout;                 /* (out_rows, n_emit) */
} fde_data;

/* Run the steps [m0, m1) of one block; an FDE_STATUS_* code. */
int fde_run(fde_data *d, fde_int m0, fde_int m1);
/* sizeof(fde_data), checked against the ctypes mirror at load. */
fde_int fde_data_size(void);

#endif
