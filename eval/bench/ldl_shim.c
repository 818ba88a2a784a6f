/* A linear solver for IPOPT's HSL loader (`linear_solver ma27`, `hsllib` = this file built as a shared library):
   MA27's four routines (ma27id_, ma27ad_, ma27bd_, ma27cd_) over a sparse LDL^T of the KKT matrix without
   pivoting, a benchmark probe of docs/speed.md (eval/bench/ldl_shim.py builds it, `python -m eval.bench.warm_paths
   --ldl-shim`), not a product path.

   ma27ad_: a minimum-degree order of the pattern (bitset elimination graph), the upper triangle of P A P^T by
   columns (each input entry its own slot: duplicates are summed by the factorisation), the elimination tree and
   the column counts of L. ma27bd_: the up-looking LDL^T; a pivot below STATIC_EPS times the largest entry is
   replaced by +-STATIC_EPS times it (minus for a row whose diagonal is zero: a constraint row of the KKT system),
   a static pivot; INFO(15) = the negative entries of D (the inertia, by Sylvester's law of the factored matrix).
   ma27cd_: the permuted triangular solves. The contexts live in a ring of CONTEXTS slots, IKEEP(1) naming the
   slot: one analysis per IPOPT solve, the solves of one process one after another. */
#include <stdlib.h>
#include <string.h>
#include <stdint.h>
#include <math.h>
#ifndef STATIC_EPS
#define STATIC_EPS 1e-12
#endif

typedef struct {
    int n, nz, cnz, *perm, *pinv, *slot, *Ap, *Ai, *Lp, *Parent, *Lnz, *Li, *Flag, *Pattern;
    double *Ax, *Lx, *D, *Y, *X; int *zero_diag;
} Ctx;
#define CONTEXTS 64
static Ctx ctxs[CONTEXTS];
static unsigned next_ctx = 0;
static Ctx *last = NULL;

static void free_ctx(Ctx *c) {
    free(c->perm); free(c->pinv); free(c->slot); free(c->Ap); free(c->Ai); free(c->Lp); free(c->Parent);
    free(c->Lnz); free(c->Li); free(c->Flag); free(c->Pattern); free(c->Ax); free(c->Lx); free(c->D); free(c->Y);
    free(c->X); free(c->zero_diag);
    memset(c, 0, sizeof(Ctx));
}

void ma27id_(int *icntl, double *cntl) {
    memset(icntl, 0, 30 * sizeof(int)); memset(cntl, 0, 5 * sizeof(double)); cntl[0] = 0.1;
}

static void min_degree(int n, int nz, const int *I, const int *J, int *perm) {
    int w = (n + 63) / 64;
    uint64_t *adj = calloc((size_t)n * w, 8), *alive = calloc(w, 8);
    for (int k = 0; k < nz; k++) {
        int i = I[k] - 1, j = J[k] - 1;
        if (i == j) continue;
        adj[(size_t)i * w + j / 64] |= 1ULL << (j % 64); adj[(size_t)j * w + i / 64] |= 1ULL << (i % 64);
    }
    for (int i = 0; i < n; i++) alive[i / 64] |= 1ULL << (i % 64);
    for (int step = 0; step < n; step++) {
        int best = -1, bd = 1 << 30;
        for (int i = 0; i < n; i++) {
            if (!(alive[i / 64] >> (i % 64) & 1)) continue;
            int d = 0;
            for (int q = 0; q < w; q++) d += __builtin_popcountll(adj[(size_t)i * w + q] & alive[q]);
            if (d < bd) { bd = d; best = i; }
        }
        int v = best; perm[step] = v; alive[v / 64] &= ~(1ULL << (v % 64));
        uint64_t *av = adj + (size_t)v * w;
        for (int u = 0; u < n; u++) {
            if (!(alive[u / 64] >> (u % 64) & 1) || !(av[u / 64] >> (u % 64) & 1)) continue;
            uint64_t *au = adj + (size_t)u * w;
            for (int q = 0; q < w; q++) au[q] |= av[q] & alive[q];
            au[u / 64] &= ~(1ULL << (u % 64));
        }
    }
    free(adj); free(alive);
}

void ma27ad_(int *N, int *NZ, int *IRN, int *ICN, int *IW, int *LIW, int *IKEEP, int *IW1, int *NSTEPS, int *IFLAG,
             int *ICNTL, double *CNTL, int *INFO, double *OPS) {
    int n = *N, nz = *NZ;
    int h = (int)(next_ctx++ % CONTEXTS);
    Ctx *c = &ctxs[h];
    free_ctx(c);
    c->n = n; c->nz = nz;
    c->perm = malloc(sizeof(int) * n); c->pinv = malloc(sizeof(int) * n);
    min_degree(n, nz, IRN, ICN, c->perm);
    for (int k = 0; k < n; k++) c->pinv[c->perm[k]] = k;
    /* upper triangle of P A P^T by columns; each input entry k gets its own slot (duplicates summed by LDL) */
    c->Ap = calloc(n + 1, sizeof(int)); c->Ai = malloc(sizeof(int) * (nz ? nz : 1)); c->slot = malloc(sizeof(int) * (nz ? nz : 1));
    int *cnt = calloc(n, sizeof(int));
    for (int k = 0; k < nz; k++) {
        int r = c->pinv[IRN[k] - 1], q = c->pinv[ICN[k] - 1]; if (r > q) { int t = r; r = q; q = t; }
        cnt[q]++;
    }
    for (int j = 0; j < n; j++) c->Ap[j + 1] = c->Ap[j] + cnt[j];
    memcpy(cnt, c->Ap, sizeof(int) * n);
    for (int k = 0; k < nz; k++) {
        int r = c->pinv[IRN[k] - 1], q = c->pinv[ICN[k] - 1]; if (r > q) { int t = r; r = q; q = t; }
        int p = cnt[q]++; c->Ai[p] = r; c->slot[k] = p;
    }
    free(cnt);
    c->Ax = malloc(sizeof(double) * (nz ? nz : 1));
    c->Lp = malloc(sizeof(int) * (n + 1)); c->Parent = malloc(sizeof(int) * n); c->Lnz = malloc(sizeof(int) * n);
    c->Flag = malloc(sizeof(int) * n); c->Pattern = malloc(sizeof(int) * n);
    for (int k = 0; k < n; k++) {
        c->Parent[k] = -1; c->Flag[k] = k; c->Lnz[k] = 0;
        for (int p = c->Ap[k]; p < c->Ap[k + 1]; p++) {
            int i = c->Ai[p];
            if (i < k) for (; c->Flag[i] != k; i = c->Parent[i]) {
                if (c->Parent[i] == -1) c->Parent[i] = k;
                c->Lnz[i]++; c->Flag[i] = k;
            }
        }
    }
    c->Lp[0] = 0;
    for (int k = 0; k < n; k++) c->Lp[k + 1] = c->Lp[k] + c->Lnz[k];
    c->cnz = c->Lp[n];
    c->Li = malloc(sizeof(int) * (c->cnz ? c->cnz : 1)); c->Lx = malloc(sizeof(double) * (c->cnz ? c->cnz : 1));
    c->D = malloc(sizeof(double) * n); c->Y = malloc(sizeof(double) * n); c->X = malloc(sizeof(double) * n);
    IKEEP[0] = h;
    memset(INFO, 0, 20 * sizeof(int));
    INFO[4] = nz; INFO[5] = 2 * n + 10; INFO[8] = c->cnz;
    *NSTEPS = 1; *IFLAG = 0; *OPS = 0.0;
}

void ma27bd_(int *N, int *NZ, int *IRN, int *ICN, double *A, int *LA, int *IW, int *LIW, int *IKEEP, int *NSTEPS,
             int *MAXFRT, int *IW1, int *ICNTL, double *CNTL, int *INFO) {
    Ctx *c = &ctxs[IKEEP[0]];
    int n = c->n;
    memset(INFO, 0, 20 * sizeof(int));
    for (int k = 0; k < c->nz; k++) c->Ax[c->slot[k]] = A[k];
    if (!c->zero_diag) c->zero_diag = malloc(sizeof(int) * n);
    for (int k = 0; k < n; k++) c->zero_diag[k] = 1;
    for (int k = 0; k < c->nz; k++) if (IRN[k] == ICN[k] && A[k] != 0.0) c->zero_diag[c->pinv[IRN[k] - 1]] = 0;
    double amax = 0; for (int k = 0; k < c->nz; k++) if (fabs(A[k]) > amax) amax = fabs(A[k]);
    double eps = STATIC_EPS * (amax > 0 ? amax : 1.0);
    int neg = 0, bad = -1;
    for (int k = 0; k < n; k++) {
        int top = n; c->Y[k] = 0.0; c->Flag[k] = k; c->Lnz[k] = 0;
        for (int p = c->Ap[k]; p < c->Ap[k + 1]; p++) {
            int i = c->Ai[p]; c->Y[i] += c->Ax[p];
            int len = 0;
            for (; c->Flag[i] != k; i = c->Parent[i]) { c->Pattern[len++] = i; c->Flag[i] = k; }
            while (len > 0) c->Pattern[--top] = c->Pattern[--len];
        }
        double dk = c->Y[k]; c->Y[k] = 0.0;
        for (; top < n; top++) {
            int i = c->Pattern[top]; double yi = c->Y[i]; c->Y[i] = 0.0;
            int p2 = c->Lp[i] + c->Lnz[i];
            for (int p = c->Lp[i]; p < p2; p++) c->Y[c->Li[p]] -= c->Lx[p] * yi;
            double lki = yi / c->D[i];
            dk -= lki * yi;
            c->Li[p2] = k; c->Lx[p2] = lki; c->Lnz[i]++;
        }
        if (!isfinite(dk)) { bad = k; break; }
        if (fabs(dk) < eps) dk = c->zero_diag[k] ? -eps : eps;  /* static pivot */
        c->D[k] = dk;
        if (dk < 0) neg++;
    }
    INFO[14] = neg; *MAXFRT = n; last = c;
    INFO[0] = bad >= 0 ? 3 : 0; INFO[1] = bad >= 0 ? bad : n;
}

void ma27cd_(int *N, double *A, int *LA, int *IW, int *LIW, double *W, int *MAXFRT, double *RHS, int *IW1,
             int *NSTEPS, int *ICNTL, int *INFO) {
    Ctx *c = last; int n = c->n; double *X = c->X;
    for (int k = 0; k < n; k++) X[k] = RHS[c->perm[k]];
    for (int j = 0; j < n; j++) for (int p = c->Lp[j]; p < c->Lp[j + 1]; p++) X[c->Li[p]] -= c->Lx[p] * X[j];
    for (int j = 0; j < n; j++) X[j] /= c->D[j];
    for (int j = n - 1; j >= 0; j--) for (int p = c->Lp[j]; p < c->Lp[j + 1]; p++) X[j] -= c->Lx[p] * X[c->Li[p]];
    for (int k = 0; k < n; k++) RHS[c->perm[k]] = X[k];
    INFO[0] = 0;
}
