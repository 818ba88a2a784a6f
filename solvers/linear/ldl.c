/* A linear solver for IPOPT's HSL loader (`linear_solver ma27`, `hsllib` = this file built as a shared library):
   MA27's four routines (ma27id_, ma27ad_, ma27bd_, ma27cd_) over a sparse LDL^T of the KKT matrix without
   pivoting, for the small KKT systems of warm starts (solvers/linear/ldl.py builds it and selects it).

   ma27ad_: the symbolic analysis of a pattern: a minimum-degree order (bitset elimination graph), the upper
   triangle of P A P^T by columns (each input entry its own slot: duplicates are summed by the factorisation), the
   elimination tree, the column counts of L, and what of the factorisation depends on the pattern only: each row's
   nonzero pattern in L in the (topological) order the factorisation visits it, the position in L of each of its
   entries and L's row indices, so that ma27bd_ is arithmetic only (the classic up-looking LDL^T's operations in
   their order: the same results to the bit). IPOPT calls it once per solve with the same pattern, so analyses
   are cached per thread by pattern (its hash, then the whole pattern compared). ma27bd_: the up-looking LDL^T; a
   pivot below STATIC_EPS times the largest entry is replaced by +-STATIC_EPS times it (minus for a row whose
   diagonal is zero: a constraint row of the KKT system, and for a negative pivot), a static pivot; INFO(15) =
   the negative entries of D (the inertia, by Sylvester's law of the factored matrix). ma27cd_: the permuted
   triangular solves.

   The numeric contexts live in a per-thread ring of CONTEXTS slots: IKEEP(1) names the slot and IKEEP(2) its
   stamp, ma27bd_ copies both into IW(1..2), which IPOPT passes on to ma27cd_; a slot reused since (more than
   CONTEXTS analyses on this thread in between) is an error (IFLAG -1), never another matrix's factor; stamps are
   unique across threads, so a context handed to another thread is refused too. A thread's contexts and cached
   analyses are freed when it ends. Entries with an index outside 1..N are ignored (INFO(1) = 1 from ma27ad_, as
   MA27's). The library is linked with -z nodelete, so the cache outlives IPOPT's dlclose at the end of each
   solve. */
#include <stdlib.h>
#include <string.h>
#include <stdint.h>
#include <math.h>
#include <limits.h>
#include <pthread.h>
#ifndef STATIC_EPS
#define STATIC_EPS 1e-12
#endif
#define CONTEXTS 64
#define CACHED_PATTERNS 256

typedef struct Sym {
    int n, nz, cnz, cached, ndiag; uint64_t hash, phash;  /* phash: the pattern's part of hash */
    int *irn, *icn, *zero, *perm, *pinv, *slot, *Ap, *Ai, *Lp, *Parent;
    int *diag;          /* the input entries on the diagonal (in range), for a matrix's zero diagonal */
    int *Li;            /* L's row indices by columns (each column's rows increasing) */
    int *Rp, *Ri, *Rd;  /* row k of L: its columns Ri[Rp[k]..Rp[k+1]) in the order visited, their entries' Lx[Rd] */
    struct Sym *next;
} Sym;

typedef struct {
    Sym *s; int owns, stamp, n, nz, lx_size;
    int *zero_diag;
    double *Ax, *Lx, *D, *Y, *X;
} Ctx;

static __thread Ctx ring[CONTEXTS];
static __thread unsigned next_ctx = 0;
static __thread Sym *cache = NULL;
static __thread int n_cached = 0;
static __thread int registered = 0;
static unsigned stamps = 0;  /* the last stamp given, on any thread (atomic) */
static pthread_key_t exit_key;
static pthread_once_t exit_once = PTHREAD_ONCE_INIT;

#define IN_RANGE(n, I, J, k) ((I)[k] >= 1 && (I)[k] <= (n) && (J)[k] >= 1 && (J)[k] <= (n))

static void free_sym(Sym *s) {
    free(s->irn); free(s->icn); free(s->zero); free(s->perm); free(s->pinv); free(s->slot); free(s->Ap); free(s->Ai); free(s->Lp);
    free(s->Parent); free(s->diag); free(s->Li); free(s->Rp); free(s->Ri); free(s->Rd); free(s);
}

static void free_ctx(Ctx *c) {
    if (c->owns && c->s) free_sym(c->s);
    free(c->zero_diag);
    free(c->Ax); free(c->Lx); free(c->D); free(c->Y); free(c->X);
    memset(c, 0, sizeof(Ctx));
}

/* A thread's contexts and cached analyses, freed as it ends (the key's destructor). */
static void free_thread(void *unused) {
    (void)unused;
    for (int h = 0; h < CONTEXTS; h++) free_ctx(&ring[h]);
    while (cache) { Sym *s = cache->next; free_sym(cache); cache = s; }
    n_cached = 0; registered = 0;
}

static void make_exit_key(void) { pthread_key_create(&exit_key, free_thread); }

static int new_stamp(void) {
    unsigned s;
    do s = __atomic_add_fetch(&stamps, 1u, __ATOMIC_RELAXED) & INT_MAX; while (s == 0);
    return (int)s;
}

void ma27id_(int *icntl, double *cntl) {
    memset(icntl, 0, 30 * sizeof(int)); memset(cntl, 0, 5 * sizeof(double)); cntl[0] = 0.1;
}

/* A minimum-degree order of the pattern (a bitset elimination graph). A node whose diagonal is zero (`zero`: a
   constraint row of the KKT system with no regularisation, or a variable without curvature) is eligible only
   while one of its neighbours in the pattern has been eliminated and still holds its credit: eliminating the zero
   node spends that credit (two constraints of one variable would otherwise meet an exact zero pivot: after the
   variable and the first, the second's pivot cancels to 0). Every eliminated node then holds a credit of its own.
   When no node is eligible, the least degree of all. */
static void min_degree(int n, int nz, const int *I, const int *J, const int *zero, int *perm) {
    int w = (n + 63) / 64;
    uint64_t *adj = calloc((size_t)n * w, 8), *orig = calloc((size_t)n * w, 8), *alive = calloc(w, 8);
    uint64_t *credit = calloc(w, 8);
    for (int k = 0; k < nz; k++) {
        int i = I[k] - 1, j = J[k] - 1;
        if (!IN_RANGE(n, I, J, k) || i == j) continue;
        adj[(size_t)i * w + j / 64] |= 1ULL << (j % 64); adj[(size_t)j * w + i / 64] |= 1ULL << (i % 64);
    }
    memcpy(orig, adj, (size_t)n * w * 8);
    for (int i = 0; i < n; i++) alive[i / 64] |= 1ULL << (i % 64);
    for (int step = 0; step < n; step++) {
        int best = -1, bd = 1 << 30, any = -1, ad = 1 << 30, spend = -1;
        for (int i = 0; i < n; i++) {
            if (!(alive[i / 64] >> (i % 64) & 1)) continue;
            int d = 0, ok = !zero[i];
            for (int q = 0; q < w; q++) {
                d += __builtin_popcountll(adj[(size_t)i * w + q] & alive[q]);
                if (!ok && (orig[(size_t)i * w + q] & credit[q])) ok = 1;
            }
            if (ok && d < bd) { bd = d; best = i; }
            if (d < ad) { ad = d; any = i; }
        }
        int v = best >= 0 ? best : any; perm[step] = v; alive[v / 64] &= ~(1ULL << (v % 64));
        if (zero[v] && best >= 0)
            for (int q = 0; q < w && spend < 0; q++) {
                uint64_t m = orig[(size_t)v * w + q] & credit[q];
                if (m) spend = q * 64 + __builtin_ctzll(m);
            }
        if (spend >= 0) credit[spend / 64] &= ~(1ULL << (spend % 64));
        credit[v / 64] |= 1ULL << (v % 64);
        uint64_t *av = adj + (size_t)v * w;
        for (int u = 0; u < n; u++) {
            if (!(alive[u / 64] >> (u % 64) & 1) || !(av[u / 64] >> (u % 64) & 1)) continue;
            uint64_t *au = adj + (size_t)u * w;
            for (int q = 0; q < w; q++) au[q] |= av[q] & alive[q];
            au[u / 64] &= ~(1ULL << (u % 64));
        }
    }
    free(adj); free(orig); free(alive); free(credit);
}

/* FNV-1a of the pattern (`pattern_hash`), then continued over the zero diagonal (`zero_hash`): the cache's key */
static uint64_t pattern_hash(int n, int nz, const int *I, const int *J) {
    uint64_t h = 1469598103934665603ULL ^ (uint64_t)n ^ ((uint64_t)nz << 32);
    for (int k = 0; k < nz; k++) { h = (h ^ (uint32_t)I[k]) * 1099511628211ULL; h = (h ^ (uint32_t)J[k]) * 1099511628211ULL; }
    return h;
}

static uint64_t zero_hash(uint64_t h, int n, const int *zero) {
    for (int k = 0; k < n; k++) h = (h ^ (uint32_t)zero[k]) * 1099511628211ULL;
    return h;
}

static Sym *analyse(int n, int nz, const int *IRN, const int *ICN, const int *zero, uint64_t phash, uint64_t hash) {
    Sym *s = calloc(1, sizeof(Sym));
    int m = nz ? nz : 1;
    s->n = n; s->nz = nz; s->phash = phash; s->hash = hash;
    s->irn = malloc(sizeof(int) * m); s->icn = malloc(sizeof(int) * m);
    memcpy(s->irn, IRN, sizeof(int) * nz); memcpy(s->icn, ICN, sizeof(int) * nz);
    s->zero = malloc(sizeof(int) * (n ? n : 1)); memcpy(s->zero, zero, sizeof(int) * n);
    s->perm = malloc(sizeof(int) * n); s->pinv = malloc(sizeof(int) * n);
    min_degree(n, nz, IRN, ICN, zero, s->perm);
    for (int k = 0; k < n; k++) s->pinv[s->perm[k]] = k;
    /* upper triangle of P A P^T by columns; each input entry k gets its own slot (duplicates summed by LDL) */
    s->Ap = calloc(n + 1, sizeof(int)); s->Ai = malloc(sizeof(int) * m); s->slot = malloc(sizeof(int) * m);
    int *cnt = calloc(n, sizeof(int));
    for (int k = 0; k < nz; k++) {
        if (!IN_RANGE(n, IRN, ICN, k)) continue;
        int r = s->pinv[IRN[k] - 1], q = s->pinv[ICN[k] - 1]; if (r > q) { int t = r; r = q; q = t; }
        cnt[q]++;
    }
    for (int j = 0; j < n; j++) s->Ap[j + 1] = s->Ap[j] + cnt[j];
    memcpy(cnt, s->Ap, sizeof(int) * n);
    for (int k = 0; k < nz; k++) {
        if (!IN_RANGE(n, IRN, ICN, k)) { s->slot[k] = -1; continue; }
        int r = s->pinv[IRN[k] - 1], q = s->pinv[ICN[k] - 1]; if (r > q) { int t = r; r = q; q = t; }
        int p = cnt[q]++; s->Ai[p] = r; s->slot[k] = p;
    }
    /* the elimination tree and the column counts of L */
    int *flag = cnt, *lnz = calloc(n, sizeof(int));
    s->Lp = malloc(sizeof(int) * (n + 1)); s->Parent = malloc(sizeof(int) * n);
    for (int k = 0; k < n; k++) {
        s->Parent[k] = -1; flag[k] = k;
        for (int p = s->Ap[k]; p < s->Ap[k + 1]; p++) {
            int i = s->Ai[p];
            if (i < k) for (; flag[i] != k; i = s->Parent[i]) {
                if (s->Parent[i] == -1) s->Parent[i] = k;
                lnz[i]++; flag[i] = k;
            }
        }
    }
    s->Lp[0] = 0;
    for (int k = 0; k < n; k++) s->Lp[k + 1] = s->Lp[k] + lnz[k];
    s->cnz = s->Lp[n];
    /* each row's pattern as the up-looking LDL^T finds it (a walk up the elimination tree from each entry of
       column k, every walk's path stored ahead of the previous ones: a topological order), the position of each
       entry L(k,i) in Lx (column i's next) and its row index k */
    int cnz = s->cnz ? s->cnz : 1, *pattern = malloc(sizeof(int) * n);
    s->Li = malloc(sizeof(int) * cnz); s->Ri = malloc(sizeof(int) * cnz); s->Rd = malloc(sizeof(int) * cnz);
    s->Rp = malloc(sizeof(int) * (n + 1));
    for (int k = 0; k < n; k++) { lnz[k] = 0; flag[k] = -1; }
    s->Rp[0] = 0;
    for (int k = 0, q = 0; k < n; k++) {
        int top = n; flag[k] = k;
        for (int p = s->Ap[k]; p < s->Ap[k + 1]; p++) {
            int i = s->Ai[p], len = 0;
            for (; flag[i] != k; i = s->Parent[i]) { pattern[len++] = i; flag[i] = k; }
            while (len > 0) pattern[--top] = pattern[--len];
        }
        for (; top < n; top++, q++) {
            int i = pattern[top], p2 = s->Lp[i] + lnz[i]++;
            s->Ri[q] = i; s->Rd[q] = p2; s->Li[p2] = k;
        }
        s->Rp[k + 1] = q;
    }
    for (int k = 0; k < nz; k++) s->ndiag += IRN[k] == ICN[k] && IN_RANGE(n, IRN, ICN, k);
    s->diag = malloc(sizeof(int) * (s->ndiag ? s->ndiag : 1)); s->ndiag = 0;
    for (int k = 0; k < nz; k++)
        if (IRN[k] == ICN[k] && IN_RANGE(n, IRN, ICN, k)) s->diag[s->ndiag++] = k;
    free(cnt); free(lnz); free(pattern);
    return s;
}

static Sym *cached_analysis(int n, int nz, const int *IRN, const int *ICN, const int *zero, uint64_t ph, int *owns) {
    uint64_t h = zero_hash(ph, n, zero);
    for (Sym *s = cache; s; s = s->next)
        if (s->hash == h && s->n == n && s->nz == nz && !memcmp(s->irn, IRN, sizeof(int) * nz)
            && !memcmp(s->icn, ICN, sizeof(int) * nz) && !memcmp(s->zero, zero, sizeof(int) * n)) { *owns = 0; return s; }
    Sym *s = analyse(n, nz, IRN, ICN, zero, ph, h);
    if (n_cached < CACHED_PATTERNS) { s->cached = 1; s->next = cache; cache = s; n_cached++; *owns = 0; }
    else *owns = 1;
    return s;
}

void ma27ad_(int *N, int *NZ, int *IRN, int *ICN, int *IW, int *LIW, int *IKEEP, int *IW1, int *NSTEPS, int *IFLAG,
             int *ICNTL, double *CNTL, int *INFO, double *OPS) {
    int n = *N, nz = *NZ;
    memset(INFO, 0, 20 * sizeof(int));
    *NSTEPS = 1; *OPS = 0.0;
    if (n < 1 || nz < 0) { INFO[0] = *IFLAG = n < 1 ? -1 : -2; INFO[1] = n < 1 ? n : nz; return; }
    if (!registered) { pthread_once(&exit_once, make_exit_key); pthread_setspecific(exit_key, ring); registered = 1; }
    int h = (int)(next_ctx++ % CONTEXTS);
    Ctx *c = &ring[h];
    free_ctx(c);
    c->Ax = malloc(sizeof(double) * (nz ? nz : 1));
    c->zero_diag = malloc(sizeof(int) * n);
    c->D = malloc(sizeof(double) * n); c->Y = malloc(sizeof(double) * n); c->X = malloc(sizeof(double) * n);
    c->n = n; c->nz = nz; c->stamp = new_stamp();
    IKEEP[0] = h; IKEEP[1] = c->stamp;
    int out = 0;
    for (int k = 0; k < nz; k++) out += !IN_RANGE(n, IRN, ICN, k);
    INFO[0] = *IFLAG = out ? 1 : 0; INFO[1] = out;
    INFO[4] = nz; INFO[5] = 2 * n + 10;
}

/* The analysis for this matrix's pattern and zero diagonal (the last one of the context when both match: then
   the zero diagonal is read from that pattern's diagonal entries only). */
static int select_analysis(Ctx *c, const int *IRN, const int *ICN, const double *A) {
    int n = c->n, nz = c->nz;
    const Sym *s = c->s;
    uint64_t ph;
    for (int k = 0; k < n; k++) c->zero_diag[k] = 1;
    if (s && !memcmp(s->irn, IRN, sizeof(int) * nz) && !memcmp(s->icn, ICN, sizeof(int) * nz)) {
        for (int d = 0; d < s->ndiag; d++)
            if (A[s->diag[d]] != 0.0) c->zero_diag[IRN[s->diag[d]] - 1] = 0;
        if (!memcmp(s->zero, c->zero_diag, sizeof(int) * n)) return 0;
        ph = s->phash;
    } else {
        for (int k = 0; k < nz; k++)
            if (IRN[k] == ICN[k] && A[k] != 0.0 && IN_RANGE(n, IRN, ICN, k)) c->zero_diag[IRN[k] - 1] = 0;
        ph = pattern_hash(n, nz, IRN, ICN);
    }
    if (c->owns && c->s) free_sym(c->s);
    c->s = cached_analysis(n, nz, IRN, ICN, c->zero_diag, ph, &c->owns);
    int cnz = c->s->cnz ? c->s->cnz : 1;
    if (cnz > c->lx_size) {
        free(c->Lx);
        c->Lx = malloc(sizeof(double) * cnz); c->lx_size = c->Lx ? cnz : 0;
    }
    return !c->Lx;
}

void ma27bd_(int *N, int *NZ, int *IRN, int *ICN, double *A, int *LA, int *IW, int *LIW, int *IKEEP, int *NSTEPS,
             int *MAXFRT, int *IW1, int *ICNTL, double *CNTL, int *INFO) {
    memset(INFO, 0, 20 * sizeof(int));
    int h = IKEEP[0];
    if (h < 0 || h >= CONTEXTS || ring[h].stamp != IKEEP[1] || !ring[h].Ax || *LIW < 2 || *N != ring[h].n) {
        INFO[0] = -1; return;
    }
    if (*NZ != ring[h].nz) { INFO[0] = -2; INFO[1] = *NZ; return; }
    Ctx *c = &ring[h];
    if (select_analysis(c, IRN, ICN, A)) { INFO[0] = -1; return; }
    const Sym *s = c->s;
    int n = s->n;
    IW[0] = h; IW[1] = c->stamp;
    double amax = 0;
    for (int k = 0; k < s->nz; k++)
        if (s->slot[k] >= 0) { c->Ax[s->slot[k]] = A[k]; if (fabs(A[k]) > amax) amax = fabs(A[k]); }
    double eps = STATIC_EPS * (amax > 0 ? amax : 1.0);
    int neg = 0, bad = -1;
    double *Y = c->Y, *Lx = c->Lx, *D = c->D; const double *Ax = c->Ax;
    const int *Ap = s->Ap, *Ai = s->Ai, *Lp = s->Lp, *Li = s->Li, *Rp = s->Rp, *Ri = s->Ri, *Rd = s->Rd;
    for (int k = 0; k < n; k++) {
        Y[k] = 0.0;
        for (int p = Ap[k]; p < Ap[k + 1]; p++) Y[Ai[p]] += Ax[p];
        double dk = Y[k]; Y[k] = 0.0;
        for (int q = Rp[k]; q < Rp[k + 1]; q++) {
            int i = Ri[q], p2 = Rd[q]; double yi = Y[i]; Y[i] = 0.0;
            for (int p = Lp[i]; p < p2; p++) Y[Li[p]] -= Lx[p] * yi;
            double lki = yi / D[i];
            dk -= lki * yi;
            Lx[p2] = lki;
        }
        if (!isfinite(dk)) { bad = k; break; }
        /* static pivot; a negative one stays negative (counted as positive, IPOPT would skip its inertia
           correction) */
        if (fabs(dk) < eps) dk = c->zero_diag[s->perm[k]] || dk < 0 ? -eps : eps;
        c->D[k] = dk;
        if (dk < 0) neg++;
    }
    INFO[14] = neg; *MAXFRT = n; INFO[8] = s->cnz;
    INFO[0] = bad >= 0 ? 3 : 0; INFO[1] = bad >= 0 ? bad : n;
}

void ma27cd_(int *N, double *A, int *LA, int *IW, int *LIW, double *W, int *MAXFRT, double *RHS, int *IW1,
             int *NSTEPS, int *ICNTL, int *INFO) {
    int h = IW[0];
    if (h < 0 || h >= CONTEXTS || ring[h].stamp != IW[1] || !ring[h].s || !ring[h].Lx || *N != ring[h].n) {
        for (int k = 0; k < *N; k++) RHS[k] = NAN;  /* never another matrix's solve: IPOPT sees a failed step */
        return;
    }
    Ctx *c = &ring[h]; const Sym *s = c->s; int n = s->n; double *X = c->X;
    const int *Lp = s->Lp, *Li = s->Li, *perm = s->perm; const double *Lx = c->Lx, *D = c->D;
    for (int k = 0; k < n; k++) X[k] = RHS[perm[k]];
    /* L's rows below the diagonal only (Li[p] > j): X[j] kept in a register, the same operations in their order */
    for (int j = 0; j < n; j++) { double xj = X[j]; for (int p = Lp[j]; p < Lp[j + 1]; p++) X[Li[p]] -= Lx[p] * xj; }
    for (int j = n - 1; j >= 0; j--) {
        double xj = X[j] / D[j];
        for (int p = Lp[j]; p < Lp[j + 1]; p++) xj -= Lx[p] * X[Li[p]];
        X[j] = xj;
    }
    for (int k = 0; k < n; k++) RHS[perm[k]] = X[k];
}
