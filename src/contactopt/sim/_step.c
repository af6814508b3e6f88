/* One time step (3.7)-(3.13) in native code: evaluate the fused CasADi step function
 * STEPFN (generated C, compiled into the same library), solve its LCP with co_lemke,
 * and form v_{k+1} = v_free + A z. contactopt.sim.native builds this with
 * -DSTEPFN=<name> and calls co_step through ctypes: one foreign call per step.
 */
#define casadi_int long long int
#define CO_MAX_ARG 64

int STEPFN(const double **arg, double **res, casadi_int *iw, double *w, int mem);
int co_lemke(int n, const double *M, const double *q, const double *d, double *z,
             double *T, int *basis, int max_iter, double tol, int *iters, double *wout,
             double *res);

/* sizes: n (LCP), nc (impulse columns of A), nv. buf holds [M | b | v_free | A]. */
int co_step(const double *x, double *buf, int n, int nc, int nv, const double *d,
            double *z, double *wlcp, double *T, int *basis, int max_iter, double tol,
            int *iters, double *res, casadi_int *iw, double *work, double *vnext) {
    const double *arg[CO_MAX_ARG] = {x};   /* sizes checked against STEPFN_work */
    double *out[CO_MAX_ARG] = {buf};
    if (STEPFN(arg, out, iw, work, 0)) return 4;
    const double *M = buf, *b = buf + n * n, *vf = b + n, *A = vf + nv;
    int status = co_lemke(n, M, b, d, z, T, basis, max_iter, tol, iters, wlcp, res);
    for (int i = 0; i < nv; ++i) {
        double s = vf[i];
        for (int j = 0; j < nc; ++j) s += A[i * nc + j] * z[j];
        vnext[i] = s;
    }
    return status;
}
