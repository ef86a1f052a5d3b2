/* The time loop of fodesign.fde.solve in C: P(EC)^k E (Diethelm-Ford-Freed predictor-corrector)
 * with the short-memory history of soe_history.py and the delay terms of delays.py.
 *
 * One call runs the steps [m0, m1) of one block; Python prepares a block's tables (cubic
 * stencils of y(t - d) and of the running integral G, start weights of f_0) and owns every
 * array; this file only adds the CasADi work vectors, allocated per call.  The right-hand side
 * f(t, y, y_delayed, z) and the integrand g(y) are CasADi-generated functions whose names come
 * from the compile line (-DFDE_F=..., -DFDE_G=...).  The operations are those of the Python
 * loop in the same order (sums left to right, no FMA: -ffp-contract=off), except the lag sums
 * and the mode fold, which numpy leaves to BLAS.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "loop.h"

/* CasADi-generated; the names come from the compile line (-DFDE_F=..., -DFDE_G=...) */
int FDE_F(const double **arg, double **res, fde_int *iw, double *w, int mem);
int FDE_F_WORK(fde_int *sz_arg, fde_int *sz_res, fde_int *sz_iw, fde_int *sz_w);
#ifdef FDE_G
int FDE_G(const double **arg, double **res, fde_int *iw, double *w, int mem);
int FDE_G_WORK(fde_int *sz_arg, fde_int *sz_res, fde_int *sz_iw, fde_int *sz_w);
#endif

typedef struct fde_fun {
    const double **arg;
    double **res;
    fde_int *iw;
    double *w;
} fde_fun;

static int fun_alloc(fde_fun *fn, int (*work)(fde_int *, fde_int *, fde_int *, fde_int *)) {
    fde_int na = 0, nr = 0, ni = 0, nw = 0;
    fn->arg = NULL;
    fn->res = NULL;
    fn->iw = NULL;
    fn->w = NULL;
    if (work(&na, &nr, &ni, &nw)) return 1;
    fn->arg = (const double **)calloc((size_t)(na > 0 ? na : 1), sizeof(double *));
    fn->res = (double **)calloc((size_t)(nr > 0 ? nr : 1), sizeof(double *));
    fn->iw = (fde_int *)calloc((size_t)(ni > 0 ? ni : 1), sizeof(fde_int));
    fn->w = (double *)calloc((size_t)(nw > 0 ? nw : 1), sizeof(double));
    return !(fn->arg && fn->res && fn->iw && fn->w);
}

static void fun_free(fde_fun *fn) {
    free(fn->arg);
    free(fn->res);
    free(fn->iw);
    free(fn->w);
}

typedef struct fde_ws {
    fde_fun f, g;
    double *yd, *z, *gy;
} fde_ws;

/* f(t_m, y) with y(t - d) and z of step m (row r of the block), y the current estimate; emit
 * (NULL: not wanted) receives f's second output */
static int evaluate(fde_data *d, fde_ws *k, fde_int m, fde_int r, double t, const double *y,
                    double *out, double *emit) {
    const fde_int dim = d->dim;
    const double *yd = y, *z = k->z;
    fde_int c;
    if (d->nd) {
        const fde_int nd = d->nd;
        double *row = d->Yr + (m % d->nr) * nd;
        const fde_int *fi = d->dfi + r * 4 * nd;
        const double *w = d->dw + r * 4 * nd;
        const unsigned char *early = d->dearly + r * nd, *zero = d->dzero + r * nd;
        for (c = 0; c < nd; ++c) row[c] = y[d->dsel[c]]; /* node m: the estimate */
        memcpy(k->yd, y, (size_t)dim * sizeof(double));
        for (c = 0; c < nd; ++c) {
            double v = w[c] * d->Yr[fi[c]] + w[nd + c] * d->Yr[fi[nd + c]] +
                       w[2 * nd + c] * d->Yr[fi[2 * nd + c]] +
                       w[3 * nd + c] * d->Yr[fi[3 * nd + c]];
            if (early[c])
                v = d->y0d[c];
            else if (zero[c])
                v = y[d->dsel[c]];
            k->yd[d->dsel[c]] = v;
        }
        yd = k->yd;
    }
    if (d->nw) {
#ifdef FDE_G
        const fde_int nw = d->nw;
        const fde_int i = m % d->nr, j = (m - 1 + d->nr) % d->nr;
        const fde_int *fi = d->wfi + r * 4 * nw;
        const double *w = d->ww + r * 4 * nw, *s = d->ws + r * nw;
        const unsigned char *early = d->wearly + r * nw, *zero = d->wzero + r * nw;
        double *Gm = d->Gc + i * nw, *Gj = d->Gc + j * nw, *gi = d->gv + i * nw;
        const double *gj = d->gv + j * nw;
        const double half_h = 0.5 * d->h;
        k->g.arg[0] = y;
        k->g.res[0] = k->gy;
        if (FDE_G(k->g.arg, k->g.res, k->g.iw, k->g.w, 0)) return FDE_STATUS_G_FAILED;
        d->g_evals++;
        for (c = 0; c < nw; ++c) { /* G_m = G_(m-1) + (h/2)(g_(m-1) + g_m) */
            const double gm = k->gy[d->wsel[c]];
            Gm[c] = Gj[c] + half_h * (gj[c] + gm);
            gi[c] = gm;
        }
        memset(k->z, 0, (size_t)dim * sizeof(double));
        for (c = 0; c < nw; ++c) {
            double val;
            if (zero[c]) continue; /* empty window: z = 0 */
            if (early[c])
                val = d->g0w[c] * s[c]; /* G(s) = g(y0) s before t = 0 */
            else
                val = w[c] * d->Gc[fi[c]] + w[nw + c] * d->Gc[fi[nw + c]] +
                      w[2 * nw + c] * d->Gc[fi[2 * nw + c]] +
                      w[3 * nw + c] * d->Gc[fi[3 * nw + c]];
            k->z[d->wsel[c]] = Gm[c] - val;
        }
#else
        return FDE_STATUS_G_FAILED;
#endif
    }
    k->f.arg[0] = &t;
    k->f.arg[1] = y;
    k->f.arg[2] = yd;
    k->f.arg[3] = z;
    k->f.arg[4] = d->params;
    k->f.res[0] = out;
    if (d->n_emit) k->f.res[1] = emit; /* CasADi skips an output whose pointer is NULL */
    d->f_evals++;
    return FDE_F(k->f.arg, k->f.res, k->f.iw, k->f.w, 0) ? FDE_STATUS_F_FAILED : FDE_STATUS_OK;
}

/* Entries per block of the state: the accumulators of a block (2 x 16 KiB) stay in L1/L2 while
 * every row of Z streams past once, so a step reads the history once instead of reading and
 * writing yp, base once per four rows.  Long runs per row keep the hardware prefetcher and the
 * TLB ahead of ~80 concurrent row streams (measured: 2048 entries ran the history 1.3-1.7x
 * faster than 256 at 40 006 states).  The sums per entry are unchanged. */
#define FDE_JB 2048

/* yp = y0 + sum pred[m-j] f_j, base = y0 + sum corr[m-j] f_j (the lag sums of step m); four
 * rows of Z per pass over a block of entries */
static void lags(const fde_data *d, fde_int m, fde_int r, double *restrict yp,
                 double *restrict base) {
    const fde_int dim = d->dim, KZ = d->KZ, p = m % (2 * d->B);
    fde_int q, kk, j, j0;
    for (q = 0; q < d->n_runs; ++q) {
        const fde_int a = d->runs[3 * q], b = d->runs[3 * q + 1], g = d->runs[3 * q + 2];
        const double *W0 = d->W + ((g * 2 * d->B + p) * 2) * KZ, *W1 = W0 + KZ;
        const double s0 = d->st[g * d->st_stride + r];
        const double *f0 = d->Z + (KZ - 1) * dim;
        for (j0 = a; j0 < b; j0 += FDE_JB) {
            const fde_int j1 = j0 + FDE_JB < b ? j0 + FDE_JB : b;
            for (j = j0; j < j1; ++j) yp[j] = base[j] = 0.0;
            for (kk = 0; kk + 4 <= KZ - 1; kk += 4) {
                const double *restrict z0 = d->Z + kk * dim, *restrict z1 = z0 + dim;
                const double *restrict z2 = z1 + dim, *restrict z3 = z2 + dim;
                const double a0 = W0[kk], a1 = W0[kk + 1], a2 = W0[kk + 2], a3 = W0[kk + 3];
                const double b0 = W1[kk], b1 = W1[kk + 1], b2 = W1[kk + 2], b3 = W1[kk + 3];
                for (j = j0; j < j1; ++j) {
                    yp[j] += a0 * z0[j] + a1 * z1[j] + a2 * z2[j] + a3 * z3[j];
                    base[j] += b0 * z0[j] + b1 * z1[j] + b2 * z2[j] + b3 * z3[j];
                }
            }
            for (; kk < KZ - 1; ++kk) {
                const double w0 = W0[kk], w1 = W1[kk], *restrict zk = d->Z + kk * dim;
                for (j = j0; j < j1; ++j) {
                    yp[j] += w0 * zk[j];
                    base[j] += w1 * zk[j];
                }
            }
            for (j = j0; j < j1; ++j) base[j] += s0 * f0[j];
        }
    }
}

/* H_l[j] <- q_l^B H_l[j] + sum_i q_l^(B-1-i) old_i[j] for j in [j0, j1): the sum in a register,
 * i = 0, 1, .. in order (the operations of a row accumulator, without its loads and stores);
 * inlined with the constant B = 8 (LOCAL) the i loop unrolls and the j loop vectorises */
static inline void fold(double *restrict H, const double *restrict old, const double *El,
                        double qB, fde_int dim, fde_int j0, fde_int j1, fde_int B) {
    fde_int i, j;
    for (j = j0; j < j1; ++j) {
        double a = El[0] * old[j];
        for (i = 1; i < B; ++i) a += El[i] * old[i * dim + j];
        H[j] = H[j] * qB + a;
    }
}

/* R[m mod 2B] = f_m; at the end of a block the block before leaves the ring for the modes:
 * H_l <- q_l^B H_l + sum_i q_l^(B-1-i) f_i */
static void push(fde_data *d, fde_int m, const double *fy) {
    const fde_int dim = d->dim, B = d->B, K = d->K, s = m % (2 * B);
    double *R = d->Z + K * dim;
    fde_int l, j;
    memcpy(R + s * dim, fy, (size_t)dim * sizeof(double));
    for (j = 0; j < dim; ++j) {
        const double a = fabs(fy[j]);
        if (isnan(a) || a > d->fmax[j]) d->fmax[j] = a;
    }
    if (m % B == B - 1) {
        /* per block of entries: the B ring rows of the block stay in cache for all K modes,
         * so the fold reads the ring and each mode once (same sums per entry) */
        const double *old = s < B ? R + B * dim : R;
        fde_int j0;
        for (j0 = 0; j0 < dim; j0 += FDE_JB) {
            const fde_int j1 = j0 + FDE_JB < dim ? j0 + FDE_JB : dim;
            for (l = 0; l < K; ++l) {
                double *H = d->Z + l * dim;
                const double *El = d->E + l * B, qB = d->qB[l];
                if (B == 8)
                    fold(H, old, El, qB, dim, j0, j1, 8);
                else
                    fold(H, old, El, qB, dim, j0, j1, B);
            }
        }
    }
}

/* The row of Yout that step m is stored in, or -1 (store's rule) */
static fde_int out_row(const fde_data *d, fde_int m) {
    if (d->every == 1) return m;
    if (m % d->every == 0) return m / d->every;
    return m == d->n_steps ? d->out_rows - 1 : -1;
}

/* Where the final evaluation of step m writes f's second output: its stored row, else NULL */
static double *emit_row(const fde_data *d, fde_int m) {
    const fde_int row = d->n_emit ? out_row(d, m) : -1;
    return row < 0 ? NULL : d->Eout + row * d->n_emit;
}

static void store(fde_data *d, fde_int m, fde_int r, const double *y) {
    const size_t n = (size_t)d->dim * sizeof(double);
    if (d->Yobs) memcpy(d->Yobs + r * d->dim, y, n);
    if (d->every == 1) {
        memcpy(d->Yout + m * d->dim, y, n);
        return;
    }
    if (m % d->every == 0)
        memcpy(d->Yout + (m / d->every) * d->dim, y, n);
    else if (m == d->n_steps)
        memcpy(d->Yout + (d->out_rows - 1) * d->dim, y, n);
    memcpy(d->last, y, n);
}

/* An FDE_STATUS_* code (loop.h); on NONFINITE .. G_FAILED, fail_m / fail_j / fail_v say
 * where, and step fail_m is not stored. */
int fde_run(fde_data *d, fde_int m0, fde_int m1) {
    const fde_int dim = d->dim;
    double *yp = d->work, *base = yp + dim, *y = base + dim, *fy = y + dim;
    fde_ws k;
    fde_int m, j, c;
    int status = FDE_STATUS_OK;
    k.yd = fy + dim;
    k.z = k.yd + dim;
    k.gy = k.z + dim;
    memset(k.z, 0, (size_t)dim * sizeof(double));
    if (fun_alloc(&k.f, FDE_F_WORK)) status = FDE_STATUS_NO_MEMORY;
#ifdef FDE_G
    if (fun_alloc(&k.g, FDE_G_WORK)) status = FDE_STATUS_NO_MEMORY;
#else
    k.g.arg = NULL;
    k.g.res = NULL;
    k.g.iw = NULL;
    k.g.w = NULL;
#endif
    for (m = m0; m < m1 && !status; ++m) {
        const fde_int r = m - m0;
        const double t = (double)m * d->h;
        lags(d, m, r, yp, base);
        status = evaluate(d, &k, m, r, t, yp, fy, NULL);
        for (c = 0; c < d->correctors && !status; ++c) {
            if (c) status = evaluate(d, &k, m, r, t, y, fy, NULL);
            for (j = 0; j < dim && !status; ++j) y[j] = base[j] + d->a0[j] * fy[j];
        }
        if (status) {
            d->fail_m = m;
            d->fail_j = 0;
            d->fail_v = NAN;
            break;
        }
        for (j = 0; j < dim; ++j)
            if (!isfinite(y[j])) {
                status = FDE_STATUS_NONFINITE;
                break;
            }
        if (!status)
            for (j = 0; j < dim; ++j)
                if (fabs(y[j]) > d->bound) {
                    status = FDE_STATUS_BOUND;
                    break;
                }
        if (status) {
            d->fail_m = m;
            d->fail_j = j;
            d->fail_v = y[j];
            break;
        }
        status = evaluate(d, &k, m, r, t, y, fy, emit_row(d, m));
        if (status) {
            d->fail_m = m;
            d->fail_j = 0;
            d->fail_v = NAN;
            break;
        }
        store(d, m, r, y);
        push(d, m, fy);
    }
    fun_free(&k.f);
#ifdef FDE_G
    fun_free(&k.g);
#endif
    return status;
}

fde_int fde_data_size(void) { return (fde_int)sizeof(fde_data); }
