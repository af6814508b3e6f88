/* Lemke's complementary pivoting method with a covering vector and the lexicographic
 * minimum-ratio rule: the native kernel of contactopt.sim.lcp (same algorithm, same
 * tableau layout as the NumPy reference implementation there).
 *
 * Tableau T (n rows, 2n + 2 columns, row-major): columns 0..n-1 are w, n..2n-1 are z,
 * 2n is the artificial z0 and 2n + 1 the right-hand side; initially T = [I, -M, -d, q].
 * Returns 0 solved, 1 ray termination (infeasible for a copositive-plus M), 2 iteration
 * limit, 3 bad input. z receives the solution, or on failure the almost-complementary
 * iterate with the smallest artificial z0 (the best one met); wout
 * receives M z + q and res the scaled complementarity residual (infinite on NaN).
 */
#include <math.h>

static int lex_less(const double *T, int w, int a, double pa, int b, double pb, int n) {
    /* is row a / pa lexicographically smaller than row b / pb over (rhs, w columns)? */
    double x = T[a * w + 2 * n + 1] / pa, y = T[b * w + 2 * n + 1] / pb;
    double scale = 1e-12 * (1.0 + fabs(x) + fabs(y));
    if (x < y - scale) return 1;
    if (x > y + scale) return 0;
    for (int j = 0; j < n; ++j) {
        x = T[a * w + j] / pa; y = T[b * w + j] / pb;
        scale = 1e-12 * (1.0 + fabs(x) + fabs(y));
        if (x < y - scale) return 1;
        if (x > y + scale) return 0;
    }
    return 0;
}

static void read_z(const double *T, int w, int n, const int *basis, double *z) {
    for (int i = 0; i < n; ++i) z[i] = 0.0;
    for (int i = 0; i < n; ++i)
        if (basis[i] >= n && basis[i] < 2 * n) z[basis[i] - n] = T[i * w + 2 * n + 1];
}

static void pivot(double *T, int w, int n, int r, int c) {
    double *pr = T + r * w, inv = 1.0 / pr[c];
    for (int j = 0; j < w; ++j) pr[j] *= inv;
    for (int i = 0; i < n; ++i) {
        if (i == r) continue;
        double *pi = T + i * w, f = pi[c];
        if (f == 0.0) continue;
        for (int j = 0; j < w; ++j) pi[j] -= f * pr[j];
    }
}

int co_lemke(int n, const double *M, const double *q, const double *d, double *z,
             double *T, int *basis, int max_iter, double tol, int *iters, double *wout,
             double *res) {
    int w = 2 * n + 2, status = 2, k = 0;
    for (int i = 0; i < n; ++i) if (!(d[i] > 0.0)) return 3;
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < w; ++j) T[i * w + j] = 0.0;
        T[i * w + i] = 1.0;
        for (int j = 0; j < n; ++j) T[i * w + n + j] = -M[i * n + j];
        T[i * w + 2 * n] = -d[i];
        T[i * w + 2 * n + 1] = q[i];
        basis[i] = i;
        z[i] = 0.0;
    }
    int r = -1;
    for (int i = 0; i < n; ++i)
        if (q[i] < 0.0 && (r < 0 || lex_less(T, w, i, d[i], r, d[r], n))) r = i;
    *iters = 0;
    if (r < 0) {                      /* q >= 0: z = 0 solves it */
        for (int i = 0; i < n; ++i) wout[i] = q[i];
        *res = 0.0;
        return 0;
    }
    int enter = 2 * n;
    double best_z0 = INFINITY;
    for (k = 0; k < max_iter; ++k) {
        pivot(T, w, n, r, enter);
        int leaving = basis[r];
        basis[r] = enter;
        if (leaving == 2 * n) { status = 0; break; }
        /* keep the almost-complementary iterate with the smallest z0: the best one */
        for (int i = 0; i < n; ++i)
            if (basis[i] == 2 * n && T[i * w + 2 * n + 1] < best_z0) {
                best_z0 = T[i * w + 2 * n + 1];
                read_z(T, w, n, basis, z);
            }
        enter = leaving < n ? leaving + n : leaving - n;
        r = -1;
        int z0_row = -1;
        for (int i = 0; i < n; ++i) {
            double p = T[i * w + enter];
            if (p <= tol) continue;
            if (r < 0 || lex_less(T, w, i, p, r, T[r * w + enter], n)) r = i;
        }
        if (r < 0) { status = 1; break; }
        /* prefer z0 to leave on a tie of ratios: it ends the path */
        for (int i = 0; i < n; ++i)
            if (basis[i] == 2 * n && T[i * w + enter] > tol) z0_row = i;
        if (z0_row >= 0 && z0_row != r) {
            double a = T[z0_row * w + 2 * n + 1] / T[z0_row * w + enter];
            double b = T[r * w + 2 * n + 1] / T[r * w + enter];
            if (a <= b + 1e-12 * (1.0 + fabs(b))) r = z0_row;
        }
    }
    *iters = status == 2 ? max_iter : k + 1;
    if (status == 0) read_z(T, w, n, basis, z);
    /* w = M z + q and the scaled complementarity residual of lcp.residual() */
    double viol = 0.0, qmax = 0.0;
    for (int i = 0; i < n; ++i) {
        double wi = q[i];
        for (int j = 0; j < n; ++j) wi += M[i * n + j] * z[j];
        wout[i] = wi;
        double a = fabs(z[i] * wi);
        if (-z[i] > viol) viol = -z[i];
        if (-wi > viol) viol = -wi;
        if (a > viol) viol = a;
        if (fabs(q[i]) > qmax) qmax = fabs(q[i]);
        if (wi != wi || z[i] != z[i]) viol = INFINITY;
    }
    *res = viol / (1.0 + qmax);
    return status;
}
