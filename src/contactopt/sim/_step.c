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

/* No normal row would close (b_N >= 0): z = [0, 0, gamma] with gamma the largest
 * -b_D of each contact's friction rows solves the LCP (3.10)-(3.13) without pivoting. */
static int separated(const double *M, const double *b, int n, int m, int d, double *z,
                     double *wlcp, double *res) {
    for (int i = 0; i < m; ++i) if (b[i] < 0.0) return 0;
    int nf = d > 0 ? (n - m) / (d + 1) : 0;
    for (int i = 0; i < n; ++i) z[i] = 0.0;
    for (int f = 0; f < nf; ++f) {
        double g = 0.0;
        for (int j = 0; j < d; ++j) if (-b[m + f * d + j] > g) g = -b[m + f * d + j];
        z[m + nf * d + f] = g;
    }
    for (int i = 0; i < n; ++i) {
        double wi = b[i];
        for (int j = 0; j < n; ++j) wi += M[i * n + j] * z[j];
        wlcp[i] = wi;
    }
    *res = 0.0;
    return 1;
}

/* sizes: n (LCP), nc (impulse columns of A), nv, m (normal rows), d (directions per
 * friction contact). buf holds [M | b | v_free | A]. */
int co_step(const double *x, double *buf, int n, int nc, int nv, int m, int d,
            const double *dcov, double *z, double *wlcp, double *T, int *basis,
            int max_iter, double tol, int *iters, double *res, casadi_int *iw,
            double *work, double *vnext) {
    const double *arg[CO_MAX_ARG] = {x};   /* sizes checked against STEPFN_work */
    double *out[CO_MAX_ARG] = {buf};
    if (STEPFN(arg, out, iw, work, 0)) return 4;
    const double *M = buf, *b = buf + n * n, *vf = b + n, *A = vf + nv;
    int status = 0;
    if (separated(M, b, n, m, d, z, wlcp, res)) *iters = 0;
    else status = co_lemke(n, M, b, dcov, z, T, basis, max_iter, tol, iters, wlcp, res);
    for (int i = 0; i < nv; ++i) {
        double s = vf[i];
        for (int j = 0; j < nc; ++j) s += A[i * nc + j] * z[j];
        vnext[i] = s;
    }
    return status;
}

/* Steps k0 .. N-1 of an uncontrolled, quaternion-free run without returning to Python:
 * x holds [q̄ | q | v | u | h | 1/h | p] with u and p fixed; Q ((N+1) × nq), V, Z (N × n)
 * and iters (N) are the result arrays. Stops at the first step whose LCP Lemke does not
 * solve to the residual `accept` (or whose velocity is not finite) and returns its
 * index through *stopped (N when all steps were taken) and its status.
 */
int co_run(double *x, int nq, int nv, int nu, int k0, int N, double *buf, int n, int nc,
           int m, int d, const double *dcov, double *z, double *wlcp, double *T,
           int *basis, int max_iter,
           double tol, double accept, casadi_int *iw, double *work, double *vnext,
           double *Q, double *V, double *Z, int *iters, int *stopped) {
    double h = x[2 * nq + nv + nu];
    for (int k = k0; k < N; ++k) {
        const double *q = Q + (long) k * nq, *v = V + (long) k * nv;
        for (int i = 0; i < nq; ++i) { x[i] = q[i]; x[nq + i] = q[i]; }
        for (int i = 0; i < nv; ++i) x[2 * nq + i] = v[i];
        int it = 0;
        double res = 0.0;
        int status = co_step(x, buf, n, nc, nv, m, d, dcov, z, wlcp, T, basis, max_iter,
                             tol, &it, &res, iw, work, vnext);
        if (status == 0 && !(res <= accept)) status = 5;
        double s = 0.0;
        for (int i = 0; i < nv; ++i) s += vnext[i];
        if (status == 0 && s != s) status = 6;
        if (status) { *stopped = k; return status; }
        double *q1 = Q + (long) (k + 1) * nq, *v1 = V + (long) (k + 1) * nv;
        for (int i = 0; i < nv; ++i) v1[i] = vnext[i];
        for (int i = 0; i < nq; ++i) q1[i] = q[i] + h * vnext[i];
        for (int i = 0; i < n; ++i) Z[(long) k * n + i] = z[i];
        iters[k] = it;
    }
    *stopped = N;
    return 0;
}
