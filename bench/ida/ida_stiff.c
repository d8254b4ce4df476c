/* SUNDIALS IDA on the Bari Test Set problems of test-support/src/test_set.rs, timed.
 *
 * This file owns only the C transcription of those problems (residual F = M y' - f(t, y) and
 * the analytic iteration matrix dF/dy + cj dF/dy'), their references and scales, and the
 * timing loop; it must not know anything about our Rust solver. Every problem is the one of
 * test-support/src/test_set.rs verbatim: same y0, same reference, same scale s (atol_i =
 * rtol * s_i). The consistent y'(0) is computed as our solver's IDACalcIC-like start does:
 * y'_i = f_i(t0, y0) for every differential component (F is linear in y' with unit mass),
 * y'_i = 0 for every algebraic one. IDA then runs with its defaults (dense LU, analytic
 * Jacobian, IDA_NORMAL to t_end with IDASetStopTime(t_end)), as in
 * docs/reference-counts.md.
 *
 * Environment switches for experiments: IDA_NO_TSTOP (no IDASetStopTime), IDA_CALCIC (run
 * IDACalcIC first), IDA_SETUP_ONLY (time everything except IDASolve).
 *
 * Usage: ida_stiff [R]   prints one Markdown row per problem and rtol; the time is the median
 * of R (default 21) repetitions of the whole solve, from SUNContext_Create to the last free,
 * measured with clock_gettime(CLOCK_MONOTONIC).
 */
#include <ida/ida.h>
#include <math.h>
#include <nvector/nvector_serial.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <time.h>

#include "ida_common.h"

#define MAXN 8

typedef struct {
  const char *name;
  int n;
  int dae;           /* Robertson: conservation law replaces the third equation. */
  int alg[MAXN];     /* 1 for an algebraic component. */
  double t_end;
  double y0[MAXN];
  double scale[MAXN];
  double ref[MAXN];
  int (*res)(double, N_Vector, N_Vector, N_Vector, void *);
  int (*jac)(double, double, N_Vector, N_Vector, N_Vector, SUNMatrix, void *, N_Vector,
             N_Vector, N_Vector);
} Problem;

#define J(i, j) SM_ELEMENT_D(JJ, i, j)

/* ---- Robertson (rober.f); user_data points to the `dae` flag. ---- */
static int rober_res(double t, N_Vector yy, N_Vector ypv, N_Vector rr, void *ud) {
  (void)t;
  const double *y = N_VGetArrayPointer(yy), *yp = N_VGetArrayPointer(ypv);
  double *out = N_VGetArrayPointer(rr);
  int dae = *(const int *)ud;
  double r1 = 0.04 * y[0], r2 = 1e4 * y[1] * y[2], r3 = 3e7 * y[1] * y[1];
  out[0] = yp[0] - (-r1 + r2);
  out[1] = yp[1] - (r1 - r2 - r3);
  out[2] = dae ? y[0] + y[1] + y[2] - 1.0 : yp[2] - r3;
  return 0;
}

static int rober_jac(double t, double cj, N_Vector yy, N_Vector ypv, N_Vector rr, SUNMatrix JJ,
                     void *ud, N_Vector t1, N_Vector t2, N_Vector t3) {
  (void)t; (void)ypv; (void)rr; (void)t1; (void)t2; (void)t3;
  const double *y = N_VGetArrayPointer(yy);
  int dae = *(const int *)ud;
  J(0, 0) = cj + 0.04;
  J(0, 1) = -1e4 * y[2];
  J(0, 2) = -1e4 * y[1];
  J(1, 0) = -0.04;
  J(1, 1) = cj + 1e4 * y[2] + 6e7 * y[1];
  J(1, 2) = 1e4 * y[1];
  if (dae) {
    J(2, 0) = 1.0; J(2, 1) = 1.0; J(2, 2) = 1.0;
  } else {
    J(2, 0) = 0.0; J(2, 1) = -6e7 * y[1]; J(2, 2) = cj;
  }
  return 0;
}

/* ---- Van der Pol, Test Set scaled form, eps = 1e-6 (vdpol.f). ---- */
static const double VDP_EPS = 1e-6;
static int vdp_res(double t, N_Vector yy, N_Vector ypv, N_Vector rr, void *ud) {
  (void)t; (void)ud;
  const double *y = N_VGetArrayPointer(yy), *yp = N_VGetArrayPointer(ypv);
  double *out = N_VGetArrayPointer(rr);
  out[0] = yp[0] - y[1];
  out[1] = yp[1] - ((1.0 - y[0] * y[0]) * y[1] - y[0]) / VDP_EPS;
  return 0;
}
static int vdp_jac(double t, double cj, N_Vector yy, N_Vector ypv, N_Vector rr, SUNMatrix JJ,
                   void *ud, N_Vector t1, N_Vector t2, N_Vector t3) {
  (void)t; (void)ypv; (void)rr; (void)ud; (void)t1; (void)t2; (void)t3;
  const double *y = N_VGetArrayPointer(yy);
  J(0, 0) = cj;
  J(0, 1) = -1.0;
  J(1, 0) = (2.0 * y[0] * y[1] + 1.0) / VDP_EPS;
  J(1, 1) = cj - (1.0 - y[0] * y[0]) / VDP_EPS;
  return 0;
}

/* ---- HIRES (hires.f). ---- */
static void hires_rhs(const double *y, double *f) {
  f[0] = -1.71 * y[0] + 0.43 * y[1] + 8.32 * y[2] + 0.0007;
  f[1] = 1.71 * y[0] - 8.75 * y[1];
  f[2] = -10.03 * y[2] + 0.43 * y[3] + 0.035 * y[4];
  f[3] = 8.32 * y[1] + 1.71 * y[2] - 1.12 * y[3];
  f[4] = -1.745 * y[4] + 0.43 * y[5] + 0.43 * y[6];
  f[5] = -280.0 * y[5] * y[7] + 0.69 * y[3] + 1.71 * y[4] - 0.43 * y[5] + 0.69 * y[6];
  f[6] = 280.0 * y[5] * y[7] - 1.81 * y[6];
  f[7] = -f[6];
}
static int hires_res(double t, N_Vector yy, N_Vector ypv, N_Vector rr, void *ud) {
  (void)t; (void)ud;
  const double *y = N_VGetArrayPointer(yy), *yp = N_VGetArrayPointer(ypv);
  double *out = N_VGetArrayPointer(rr);
  hires_rhs(y, out);
  for (int i = 0; i < 8; i++) out[i] = yp[i] - out[i];
  return 0;
}
static int hires_jac(double t, double cj, N_Vector yy, N_Vector ypv, N_Vector rr, SUNMatrix JJ,
                     void *ud, N_Vector t1, N_Vector t2, N_Vector t3) {
  (void)t; (void)ypv; (void)rr; (void)ud; (void)t1; (void)t2; (void)t3;
  const double *y = N_VGetArrayPointer(yy);
  double d[8][8];
  memset(d, 0, sizeof d);
  d[0][0] = -1.71; d[0][1] = 0.43; d[0][2] = 8.32;
  d[1][0] = 1.71; d[1][1] = -8.75;
  d[2][2] = -10.03; d[2][3] = 0.43; d[2][4] = 0.035;
  d[3][1] = 8.32; d[3][2] = 1.71; d[3][3] = -1.12;
  d[4][4] = -1.745; d[4][5] = 0.43; d[4][6] = 0.43;
  d[5][3] = 0.69; d[5][4] = 1.71; d[5][5] = -280.0 * y[7] - 0.43; d[5][6] = 0.69;
  d[5][7] = -280.0 * y[5];
  d[6][5] = 280.0 * y[7]; d[6][6] = -1.81; d[6][7] = 280.0 * y[5];
  d[7][5] = -280.0 * y[7]; d[7][6] = 1.81; d[7][7] = -280.0 * y[5];
  for (int i = 0; i < 8; i++)
    for (int j = 0; j < 8; j++) J(i, j) = -d[i][j] + (i == j ? cj : 0.0);
  return 0;
}

/* ---- Chemical Akzo Nobel (chemakzo.f), index 1, y6 algebraic. ---- */
static const double AK_K1 = 18.7, AK_K2 = 0.58, AK_K3 = 0.09, AK_K4 = 0.42, AK_KBIG = 34.4,
                    AK_KLA = 3.3, AK_KS = 115.83, AK_PCO2 = 0.9, AK_H = 737.0;
static int akzo_res(double t, N_Vector yy, N_Vector ypv, N_Vector rr, void *ud) {
  (void)t; (void)ud;
  const double *y = N_VGetArrayPointer(yy), *yp = N_VGetArrayPointer(ypv);
  double *out = N_VGetArrayPointer(rr);
  double sq = sqrt(y[1]);
  double y04 = y[0] * y[0] * y[0] * y[0]; /* Rust's powi(4) is repeated multiplication too. */
  double r1 = AK_K1 * y04 * sq;
  double r2 = AK_K2 * y[2] * y[3];
  double r3 = AK_K2 / AK_KBIG * y[0] * y[4];
  double r4 = AK_K3 * y[0] * y[3] * y[3];
  double r5 = AK_K4 * y[5] * y[5] * sq;
  double fin = AK_KLA * (AK_PCO2 / AK_H - y[1]);
  out[0] = yp[0] - (-2.0 * r1 + r2 - r3 - r4);
  out[1] = yp[1] - (-0.5 * r1 - r4 - 0.5 * r5 + fin);
  out[2] = yp[2] - (r1 - r2 + r3);
  out[3] = yp[3] - (-r2 + r3 - 2.0 * r4);
  out[4] = yp[4] - (r2 - r3 + r5);
  out[5] = AK_KS * y[0] * y[3] - y[5];
  /* sqrt of a negative y2 is NaN: a recoverable failure, as our solver treats it. */
  for (int i = 0; i < 6; i++)
    if (!isfinite(out[i])) return 1;
  return 0;
}
static int akzo_jac(double t, double cj, N_Vector yy, N_Vector ypv, N_Vector rr, SUNMatrix JJ,
                    void *ud, N_Vector t1, N_Vector t2, N_Vector t3) {
  (void)t; (void)ypv; (void)rr; (void)ud; (void)t1; (void)t2; (void)t3;
  const double *y = N_VGetArrayPointer(yy);
  double sq = sqrt(y[1]);
  double r11 = 4.0 * AK_K1 * y[0] * y[0] * y[0] * sq;
  double r12 = 0.5 * AK_K1 * y[0] * y[0] * y[0] * y[0] / sq;
  double r23 = AK_K2 * y[3], r24 = AK_K2 * y[2];
  double r31 = AK_K2 / AK_KBIG * y[4], r35 = AK_K2 / AK_KBIG * y[0];
  double r41 = AK_K3 * y[3] * y[3], r44 = 2.0 * AK_K3 * y[0] * y[3];
  double r52 = 0.5 * AK_K4 * y[5] * y[5] / sq, r56 = 2.0 * AK_K4 * y[5] * sq;
  double fin2 = -AK_KLA;
  double d[6][6];
  memset(d, 0, sizeof d);
  d[0][0] = -2.0 * r11 - r31 - r41; d[0][1] = -2.0 * r12; d[0][2] = r23; d[0][3] = r24 - r44;
  d[0][4] = -r35;
  d[1][0] = -0.5 * r11 - r41; d[1][1] = -0.5 * r12 - 0.5 * r52 + fin2; d[1][3] = -r44;
  d[1][5] = -0.5 * r56;
  d[2][0] = r11 + r31; d[2][1] = r12; d[2][2] = -r23; d[2][3] = -r24; d[2][4] = r35;
  d[3][0] = r31 - 2.0 * r41; d[3][2] = -r23; d[3][3] = -r24 - 2.0 * r44; d[3][4] = r35;
  d[4][0] = -r31; d[4][1] = r52; d[4][2] = r23; d[4][3] = r24; d[4][4] = -r35; d[4][5] = r56;
  d[5][0] = AK_KS * y[3]; d[5][3] = AK_KS * y[0]; d[5][5] = -1.0;
  for (int i = 0; i < 6; i++)
    for (int j = 0; j < 6; j++) {
      double mass = (i == j && i < 5) ? cj : 0.0;
      J(i, j) = i < 5 ? mass - d[i][j] : d[i][j];
    }
  return 0;
}

static const double ROBER_1E5[3] = {0.017865921142099877, 7.274751468436507e-08,
                                    0.982134006110383};
static const double ROBER_1E11[3] = {0.2083340149701255e-07, 0.8333360770334713e-13,
                                     0.9999999791665050};

static Problem problems[7];
static int rober_flags[4] = {0, 1, 0, 1};

static void setup_problems(void) {
  const char *rnames[4] = {"rober", "rober_dae", "rober_long", "rober_dae_long"};
  for (int p = 0; p < 4; p++) {
    Problem *q = &problems[p];
    memset(q, 0, sizeof *q);
    q->name = rnames[p];
    q->n = 3;
    q->dae = rober_flags[p];
    q->alg[2] = q->dae;
    q->t_end = p < 2 ? 1e5 : 1e11;
    q->y0[0] = 1.0;
    q->scale[0] = 1e-4; q->scale[1] = 1e-10; q->scale[2] = 1e-2;
    memcpy(q->ref, p < 2 ? ROBER_1E5 : ROBER_1E11, sizeof ROBER_1E5);
    q->res = rober_res;
    q->jac = rober_jac;
  }
  Problem *v = &problems[4];
  memset(v, 0, sizeof *v);
  v->name = "vdpol"; v->n = 2; v->t_end = 2.0;
  v->y0[0] = 2.0;
  v->scale[0] = v->scale[1] = 1.0;
  v->ref[0] = 0.1706167732170483e+01; v->ref[1] = -0.8928097010247975e+00;
  v->res = vdp_res; v->jac = vdp_jac;

  Problem *h = &problems[5];
  memset(h, 0, sizeof *h);
  h->name = "hires"; h->n = 8; h->t_end = 321.8122;
  h->y0[0] = 1.0; h->y0[7] = 0.0057;
  const double href[8] = {0.7371312573325668e-3, 0.1442485726316185e-3, 0.5888729740967575e-4,
                          0.1175651343283149e-2, 0.2386356198831331e-2, 0.6238968252742796e-2,
                          0.2849998395185769e-2, 0.2850001604814231e-2};
  for (int i = 0; i < 8; i++) { h->scale[i] = 1e-4; h->ref[i] = href[i]; }
  h->res = hires_res; h->jac = hires_jac;

  Problem *a = &problems[6];
  memset(a, 0, sizeof *a);
  a->name = "chemakzo"; a->n = 6; a->t_end = 180.0;
  const double ay0[6] = {0.444, 0.00123, 0.0, 0.007, 0.0, AK_KS * 0.444 * 0.007};
  const double aref[6] = {0.1150794920661702, 0.1203831471567715e-2, 0.1611562887407974,
                          0.3656156421249283e-3, 0.1708010885264404e-1, 0.4873531310307455e-2};
  for (int i = 0; i < 6; i++) { a->y0[i] = ay0[i]; a->scale[i] = 1e-4; a->ref[i] = aref[i]; }
  a->alg[5] = 1;
  a->res = akzo_res; a->jac = akzo_jac;
}

typedef struct {
  Counts c;
  double error;
  int flag;
} Outcome;

/* One complete solve: everything from the context to the last free is inside the timing. */
static Outcome solve_once(const Problem *p, double rtol) {
  Outcome o;
  memset(&o, 0, sizeof o);
  int n = p->n;
  void *ud = (void *)&p->dae;
  SUNContext ctx;
  SUNContext_Create(NULL, &ctx);
  N_Vector yy = N_VNew_Serial(n, ctx), yp = N_VNew_Serial(n, ctx), av = N_VNew_Serial(n, ctx);
  double *y = N_VGetArrayPointer(yy), *ypd = N_VGetArrayPointer(yp), *a = N_VGetArrayPointer(av);
  for (int i = 0; i < n; i++) {
    y[i] = p->y0[i];
    ypd[i] = 0.0;
    a[i] = rtol * p->scale[i];
  }
  /* Consistent y'(0): F is y' - f for the differential rows, so y'_i = -F_i(t0, y0, 0). */
  N_Vector r0 = N_VNew_Serial(n, ctx);
  p->res(0.0, yy, yp, r0, ud);
  const double *r = N_VGetArrayPointer(r0);
  for (int i = 0; i < n; i++) ypd[i] = p->alg[i] ? 0.0 : -r[i];
  N_VDestroy(r0);

  void *mem = IDACreate(ctx);
  IDAInit(mem, p->res, 0.0, yy, yp);
  IDASVtolerances(mem, rtol, av);
  IDASetUserData(mem, ud);
  SUNMatrix A = SUNDenseMatrix(n, n, ctx);
  SUNLinearSolver LS = SUNLinSol_Dense(yy, A, ctx);
  IDASetLinearSolver(mem, LS, A);
  IDASetJacFn(mem, p->jac);
  IDASetMaxNumSteps(mem, 100000);
  /* The stop time reproduces the published counts exactly on the problems that are not
   * round-off sensitive (without it IDA oversteps t_end and interpolates: one residual fewer
   * and a slightly different final value). Our runs stop at t_end the same way. */
  if (!getenv("IDA_NO_TSTOP")) IDASetStopTime(mem, p->t_end);
  /* IDA_CALCIC: IDACalcIC from the given y'(0) (an experiment, not used in the table). */
  if (getenv("IDA_CALCIC")) {
    N_Vector id = N_VNew_Serial(n, ctx);
    for (int i = 0; i < n; i++) N_VGetArrayPointer(id)[i] = p->alg[i] ? 0.0 : 1.0;
    IDASetId(mem, id);
    IDACalcIC(mem, IDA_YA_YDP_INIT, p->t_end);
    N_VDestroy(id);
  }
  double tret;
  /* IDA_SETUP_ONLY measures the fixed cost: everything but the integration itself. */
  o.flag = getenv("IDA_SETUP_ONLY") ? 0 : IDASolve(mem, p->t_end, &tret, yy, yp, IDA_NORMAL);
  o.c = read_counts(mem);
  double err = 0.0;
  for (int i = 0; i < n; i++) {
    double e = fabs(y[i] - p->ref[i]) / (fabs(p->ref[i]) + p->scale[i]);
    if (e > err) err = e;
  }
  o.error = err;
  IDAFree(&mem);
  SUNLinSolFree(LS);
  SUNMatDestroy(A);
  N_VDestroy(yy);
  N_VDestroy(yp);
  N_VDestroy(av);
  SUNContext_Free(&ctx);
  return o;
}

/* The work-precision data: every problem at rtol = 10^(-q/4), q = 12 ... 38, once; rows
   `problem | rtol | steps | nre | error` (wp.py fits and compares the lines). */
static void work_precision(void) {
  for (int p = 0; p < 7; p++) {
    for (int q = 12; q <= 38; q++) {
      double rtol = pow(10.0, -q / 4.0);
      Outcome o = solve_once(&problems[p], rtol);
      if (o.flag < 0) continue;
      printf("| %s | %.3e | %ld | %ld | %.3e |\n", problems[p].name, rtol, o.c.steps, o.c.nre,
             o.error);
    }
  }
}

int main(int argc, char **argv) {
  setup_problems();
  if (argc > 1 && strcmp(argv[1], "wp") == 0) {
    work_precision();
    return 0;
  }
  int reps = argc > 1 ? atoi(argv[1]) : 21;
  if (reps < 1) reps = 1;
  double *times = malloc(sizeof(double) * (size_t)reps);
  printf("| problem | rtol | steps | nre | nje | nlu | nni | ncfn | netf | error | median us | "
         "min us |\n");
  printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  const double rtols[3] = {1e-4, 1e-6, 1e-8};
  for (int p = 0; p < 7; p++) {
    for (int k = 0; k < 3; k++) {
      Outcome o = solve_once(&problems[p], rtols[k]); /* warm-up, and the statistics */
      for (int r = 0; r < reps; r++) {
        double t0 = now_seconds();
        Outcome again = solve_once(&problems[p], rtols[k]);
        times[r] = now_seconds() - t0;
        if (again.c.steps != o.c.steps) fprintf(stderr, "nondeterministic step count\n");
      }
      double median = sorted_median(times, reps);
      printf("| %s | %.0e | %ld | %ld | %ld | %ld | %ld | %ld | %ld | %.2e | %.1f | %.1f |%s\n",
             problems[p].name, rtols[k], o.c.steps, o.c.nre, o.c.nje, o.c.nlu, o.c.nni,
             o.c.ncfn, o.c.netf, o.error, 1e6 * median, 1e6 * times[0],
             o.flag < 0 ? " FAILED" : "");
    }
  }
  free(times);
  return 0;
}
