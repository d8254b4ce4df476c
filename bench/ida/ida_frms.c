/* SUNDIALS IDA on the frms motor + beam model with N beam modes, transliterated from the
 * hand-written Rust baseline test-support/src/frms.rs (its residual, its iteration matrix, its
 * parameters and its exact consistent initial state), timed.
 *
 * This file owns only the transliteration and the timing loop; the equations and their
 * derivation are documented in test-support/src/frms.rs and must be changed there first. The run is
 * that of bench::measure::frms_config: from rest over [0, 0.5] s, f = 50 Hz, rtol 1e-6, scalar
 * atol = 1e-3 rtol, stopping exactly at t_end (IDASetStopTime), dense LU, analytic Jacobian,
 * y'(0) given (IDA does not run IDACalcIC here).
 *
 * Usage: ida_frms run [R] [N]   prints one Markdown row: statistics, peak omega over the
 *                               internal steps, median and minimum time of R solves.
 *        ida_frms check [N]     prints F and G at a few fixed states, for comparison with
 *                               `vs_ida frms-check` (the Rust model at the same states).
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

#define MAXMODES 16
static const double PI = 3.14159265358979323846;

/* The parameters of docs/frms-model.md (FrmsParams::default). */
typedef struct {
  double l, b, h, e, rho, m_e, j_r, l_b, d, rho_b, damping, g, m_s, mu, v_s, p, psi_f, r, l_s, m,
      u_ref, f_ref, alpha, f;
} Params;

static Params default_params(void) {
  Params p = {0.400, 0.045,  0.003, 25.24e9,   2030.0,     1.0,    0.005, 0.800,
              0.010, 7850.0, 0.0005, 9.8,      2.0,        0.1,    1e-3,  4.0,
              0.3,   3.201,  1.5455e-3, -0.6955e-3, 133.91, 50.0, 0.5,   50.0};
  return p;
}

/* FrmsHand: the derived constants. */
typedef struct {
  int n;
  Params par;
  double m_tt, m_tk[MAXMODES], m_beam, tip[MAXMODES], stiffness[MAXMODES], amplitude, friction;
} Frms;

static const double PHASE[3] = {0.0, 2.0 * 3.14159265358979323846 / 3.0,
                                -2.0 * 3.14159265358979323846 / 3.0};
static const double SUPPLY[3] = {0.0, 2.0 * 3.14159265358979323846 / 3.0,
                                 4.0 * 3.14159265358979323846 / 3.0};

/* cantilever_beta: Newton on cos b + sech b from (k - 1/2) pi. */
static double cantilever_beta(int k) {
  double beta = ((double)k - 0.5) * PI;
  for (int it = 0; it < 50; it++) {
    double sech = 1.0 / cosh(beta);
    double g = cos(beta) + sech;
    double slope = -sin(beta) - sech * tanh(beta);
    double step = g / slope;
    beta -= step;
    if (fabs(step) <= 1e-15 * beta) break;
  }
  return beta;
}

static double cantilever_sigma(double beta) {
  double eps = exp(-beta);
  return (1.0 + eps * eps + 2.0 * eps * cos(beta)) / (1.0 - eps * eps + 2.0 * eps * sin(beta));
}

static void frms_new(Frms *s, int n_modes, Params p) {
  memset(s, 0, sizeof *s);
  s->n = n_modes;
  s->par = p;
  double rr = p.d / 2.0;
  double area = p.b * p.h;
  double inertia = p.b * (p.h * p.h * p.h) / 12.0; /* powi(3) */
  double j_b = PI * p.rho_b * (p.d * p.d * p.d * p.d) * p.l_b / 32.0;
  double m_beam = p.rho * area * p.l;
  for (int k = 1; k <= n_modes; k++) {
    double beta = cantilever_beta(k);
    double a_k = 2.0 * cantilever_sigma(beta) / beta;
    double c_k = k % 2 == 1 ? 2.0 : -2.0;
    s->m_tk[k - 1] = rr * (m_beam * a_k + p.m_e * c_k);
    s->tip[k - 1] = c_k;
    s->stiffness[k - 1] = p.e * inertia * (beta * beta * beta * beta) / (p.l * p.l * p.l);
  }
  s->m_tt = p.j_r + j_b + (p.m_s + m_beam + p.m_e) * rr * rr;
  s->m_beam = m_beam;
  s->amplitude = p.u_ref * pow(p.f / p.f_ref, p.alpha);
  s->friction = rr * p.mu * p.m_s * p.g;
}

static int n_states(const Frms *s) { return 2 * s->n + 6; }

static void supply(const Frms *s, double t, double u[3]) {
  double phase = 2.0 * PI * s->par.f * t;
  for (int m = 0; m < 3; m++) u[m] = s->amplitude * sin(phase - SUPPLY[m]);
}

static void initial_state(const Frms *s, double t0, double *y0, double *yp0) {
  int dim = n_states(s), cur = 2 * s->n + 2;
  const Params *p = &s->par;
  for (int i = 0; i < dim; i++) y0[i] = yp0[i] = 0.0;
  double u[3];
  supply(s, t0, u);
  double total = (u[0] + u[1] + u[2]) / (p->l_s + 2.0 * p->m);
  for (int m = 0; m < 3; m++) yp0[cur + m] = (u[m] - p->m * total) / (p->l_s - p->m);
}

static void residual(const Frms *s, double t, const double *y, const double *yp, double *out) {
  int n = s->n, om = n + 1, cur = 2 * n + 2, work = 2 * n + 5;
  const Params *p = &s->par;
  double theta = y[0], omega = y[om], rr = p->d / 2.0;
  out[0] = yp[0] - omega;
  for (int k = 1; k <= n; k++) out[k] = yp[k] - y[om + k];
  double tip_accel = 0.0, coupling = 0.0;
  for (int k = 0; k < n; k++) {
    double qdd = yp[om + 1 + k];
    tip_accel += s->tip[k] * qdd;
    coupling += s->m_tk[k] * qdd;
  }
  double pth = p->p * theta;
  double sines[3];
  for (int m = 0; m < 3; m++) sines[m] = sin(pth - PHASE[m]);
  const double *currents = y + cur;
  /* Rust's iterator sum starts from 0.0 and adds in order. */
  double torque_sum = 0.0;
  for (int m = 0; m < 3; m++) torque_sum += currents[m] * sines[m];
  double friction = s->friction * tanh(rr * omega / p->v_s);
  out[om] = s->m_tt * yp[om] + coupling + p->damping * omega + p->p * p->psi_f * torque_sum +
            friction;
  for (int j = 0; j < n; j++)
    out[om + 1 + j] = s->m_tk[j] * yp[om] + s->m_beam * yp[om + 1 + j] +
                      p->m_e * s->tip[j] * tip_accel + s->stiffness[j] * y[1 + j];
  double u[3];
  supply(s, t, u);
  double rate_sum = yp[cur] + yp[cur + 1] + yp[cur + 2];
  double power = 0.0;
  for (int m = 0; m < 3; m++) {
    out[cur + m] = (p->l_s - p->m) * yp[cur + m] + p->m * rate_sum + p->r * currents[m] -
                   p->p * p->psi_f * omega * sines[m] - u[m];
    power += p->r * currents[m] * currents[m] - u[m] * currents[m];
  }
  out[work] = yp[work] + p->damping * omega * omega + power + omega * friction;
}

/* G = dF/dy + cj dF/dy' into a column-major dim x dim array. */
static void jacobian(const Frms *s, double t, const double *y, double c_j, double *jac, int ld) {
#define G(r, c) jac[(size_t)(c) * (size_t)ld + (size_t)(r)]
  int n = s->n, om = n + 1, cur = 2 * n + 2, work = 2 * n + 5, dim = n_states(s);
  const Params *p = &s->par;
  for (int c = 0; c < dim; c++)
    for (int r = 0; r < dim; r++) G(r, c) = 0.0;
  double theta = y[0], omega = y[om], rr = p->d / 2.0;
  for (int k = 0; k <= n; k++) {
    G(k, k) = c_j;
    G(k, om + k) = -1.0;
  }
  double pth = p->p * theta, sines[3], cosines[3];
  for (int m = 0; m < 3; m++) {
    sines[m] = sin(pth - PHASE[m]);
    cosines[m] = cos(pth - PHASE[m]);
  }
  const double *currents = y + cur;
  double x = rr * omega / p->v_s, th = tanh(x), sech2 = 1.0 - th * th, kp = p->p * p->psi_f;
  double cs = 0.0;
  for (int m = 0; m < 3; m++) cs += currents[m] * cosines[m];
  G(om, 0) = kp * p->p * cs;
  G(om, om) = c_j * s->m_tt + p->damping + s->friction * sech2 * rr / p->v_s;
  for (int k = 0; k < n; k++) G(om, om + 1 + k) = c_j * s->m_tk[k];
  for (int m = 0; m < 3; m++) G(om, cur + m) = kp * sines[m];
  for (int j = 0; j < n; j++) {
    int row = om + 1 + j;
    G(row, 1 + j) = s->stiffness[j];
    G(row, om) = c_j * s->m_tk[j];
    double scale = c_j * p->m_e * s->tip[j];
    for (int k = 0; k < n; k++) G(row, om + 1 + k) = scale * s->tip[k];
    G(row, row) += c_j * s->m_beam;
  }
  for (int m = 0; m < 3; m++) {
    int row = cur + m;
    G(row, 0) = -kp * p->p * omega * cosines[m];
    G(row, om) = -kp * sines[m];
    for (int l = 0; l < 3; l++) G(row, cur + l) = c_j * p->m;
    G(row, row) = c_j * p->l_s + p->r;
  }
  double u[3];
  supply(s, t, u);
  G(work, work) = c_j;
  G(work, om) = 2.0 * p->damping * omega + s->friction * (th + x * sech2);
  for (int m = 0; m < 3; m++) G(work, cur + m) = 2.0 * p->r * currents[m] - u[m];
#undef G
}

/* IDA callbacks. */
static int ida_res(double t, N_Vector yy, N_Vector ypv, N_Vector rr, void *ud) {
  residual((const Frms *)ud, t, N_VGetArrayPointer(yy), N_VGetArrayPointer(ypv),
           N_VGetArrayPointer(rr));
  return 0;
}
static int ida_jac(double t, double cj, N_Vector yy, N_Vector ypv, N_Vector rr, SUNMatrix JJ,
                   void *ud, N_Vector t1, N_Vector t2, N_Vector t3) {
  (void)ypv; (void)rr; (void)t1; (void)t2; (void)t3;
  const Frms *s = (const Frms *)ud;
  jacobian(s, t, N_VGetArrayPointer(yy), cj, SUNDenseMatrix_Data(JJ),
           (int)SUNDenseMatrix_Rows(JJ));
  return 0;
}

typedef struct {
  Counts c;
  double peak_omega;
} Outcome;

/* What solve_run records besides the counts: y(t_end) and the largest |y_i| seen after any
 * step (either may be NULL). */
typedef struct {
  double *y_end, *scale;
} Record;

static Outcome solve_run(const Frms *s, double rtol, double t_end, long max_steps, Record rec);

static Outcome solve_once(const Frms *s, double rtol, double t_end) {
  Record none = {NULL, NULL};
  return solve_run(s, rtol, t_end, 100000, none);
}

static Outcome solve_run(const Frms *s, double rtol, double t_end, long max_steps, Record rec) {
  Outcome o;
  memset(&o, 0, sizeof o);
  int dim = n_states(s);
  SUNContext ctx;
  SUNContext_Create(NULL, &ctx);
  N_Vector yy = N_VNew_Serial(dim, ctx), yp = N_VNew_Serial(dim, ctx);
  initial_state(s, 0.0, N_VGetArrayPointer(yy), N_VGetArrayPointer(yp));
  void *mem = IDACreate(ctx);
  IDAInit(mem, ida_res, 0.0, yy, yp);
  IDASStolerances(mem, rtol, 1e-3 * rtol);
  IDASetUserData(mem, (void *)s);
  SUNMatrix A = SUNDenseMatrix(dim, dim, ctx);
  SUNLinearSolver LS = SUNLinSol_Dense(yy, A, ctx);
  IDASetLinearSolver(mem, LS, A);
  IDASetJacFn(mem, ida_jac);
  IDASetMaxNumSteps(mem, max_steps);
  IDASetStopTime(mem, t_end);
  /* One internal step at a time to record the peak speed, as bench::measure::run does. */
  double tret = 0.0, peak = -INFINITY;
  const double *y = N_VGetArrayPointer(yy);
  int flag;
  do {
    flag = IDASolve(mem, t_end, &tret, yy, yp, IDA_ONE_STEP);
    if (y[s->n + 1] > peak) peak = y[s->n + 1];
    if (rec.scale)
      for (int i = 0; i < dim; i++)
        if (fabs(y[i]) > rec.scale[i]) rec.scale[i] = fabs(y[i]);
  } while (flag == IDA_SUCCESS);
  if (rec.y_end) memcpy(rec.y_end, y, sizeof(double) * (size_t)dim);
  if (flag != IDA_TSTOP_RETURN) fprintf(stderr, "IDASolve returned %d at t = %g\n", flag, tret);
  o.peak_omega = peak;
  o.c = read_counts(mem);
  IDAFree(&mem);
  SUNLinSolFree(LS);
  SUNMatDestroy(A);
  N_VDestroy(yy);
  N_VDestroy(yp);
  SUNContext_Free(&ctx);
  return o;
}

/* The check states: deterministic, O(1)-scaled values of every component (the same formula
 * as `vs_ida frms-check`). */
static void check_state(int which, int dim, double *t, double *y, double *yp) {
  *t = 0.013 * (double)(which + 1);
  for (int i = 0; i < dim; i++) {
    y[i] = sin(1.3 * (double)(i + 1) + 0.7 * (double)which);
    yp[i] = cos(0.9 * (double)(i + 1) - 0.4 * (double)which);
  }
}

int main(int argc, char **argv) {
  const char *mode = argc > 1 ? argv[1] : "run";
  Frms s;
  if (strcmp(mode, "check") == 0) {
    int n = argc > 2 ? atoi(argv[2]) : 2;
    if (n < 1 || n > MAXMODES) return 2;
    frms_new(&s, n, default_params());
    int dim = n_states(&s);
    double t, y[2 * MAXMODES + 6], yp[2 * MAXMODES + 6], out[2 * MAXMODES + 6];
    double jac[(2 * MAXMODES + 6) * (2 * MAXMODES + 6)];
    initial_state(&s, 0.0, y, yp);
    for (int i = 0; i < dim; i++) printf("yp0 %d %.17e\n", i, yp[i]);
    for (int w = 0; w < 3; w++) {
      check_state(w, dim, &t, y, yp);
      residual(&s, t, y, yp, out);
      for (int i = 0; i < dim; i++) printf("F %d %d %.17e\n", w, i, out[i]);
      jacobian(&s, t, y, 1234.5, jac, dim);
      for (int c = 0; c < dim; c++)
        for (int r = 0; r < dim; r++) printf("G %d %d %d %.17e\n", w, r, c, jac[c * dim + r]);
    }
    return 0;
  }
  if (strcmp(mode, "wp") == 0) {
    /* Work-precision rows as `vs_ida frms-wp N 0`: rtol = 10^(-q/4), q = 16 ... 32, atol =
     * 1e-3 rtol; error = the largest deviation of a state at t_end from IDA's own run at rtol
     * 1e-11, relative to that state's largest magnitude along the reference run. */
    int n = argc > 2 ? atoi(argv[2]) : 2;
    if (n < 1 || n > MAXMODES) return 2;
    frms_new(&s, n, default_params());
    int dim = n_states(&s);
    double reference[2 * MAXMODES + 6], scale[2 * MAXMODES + 6], y_end[2 * MAXMODES + 6];
    for (int i = 0; i < dim; i++) scale[i] = 0.0;
    Record ref = {reference, scale};
    solve_run(&s, 1e-11, 0.5, 10000000, ref);
    for (int q = 16; q <= 32; q++) {
      double rtol = pow(10.0, -(double)q / 4.0);
      Record rec = {y_end, NULL};
      Outcome o = solve_run(&s, rtol, 0.5, 10000000, rec);
      double error = 0.0;
      for (int i = 0; i < dim; i++) {
        double e = fabs(y_end[i] - reference[i]) / (scale[i] > 0.0 ? scale[i] : 1e-300);
        if (e > error) error = e;
      }
      printf("| frms%d_eta0e0 | %.3e | %ld | %ld | %.3e |\n", n, rtol, o.c.steps, o.c.nre, error);
    }
    return 0;
  }
  int reps = argc > 2 ? atoi(argv[2]) : 21;
  int n = argc > 3 ? atoi(argv[3]) : 2;
  if (reps < 1) reps = 1;
  if (n < 1 || n > MAXMODES) return 2;
  frms_new(&s, n, default_params());
  double rtol = 1e-6, t_end = 0.5;
  Outcome o = solve_once(&s, rtol, t_end);
  double *times = malloc(sizeof(double) * (size_t)reps);
  for (int r = 0; r < reps; r++) {
    double t0 = now_seconds();
    solve_once(&s, rtol, t_end);
    times[r] = now_seconds() - t0;
  }
  double median = sorted_median(times, reps);
  printf("| solver | N | rtol | steps | nre | nje | nlu | nni | ncfn | netf | peak omega | "
         "median us | min us |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  printf("| ida | %d | %.0e | %ld | %ld | %ld | %ld | %ld | %ld | %ld | %.6f | %.1f | %.1f |\n", n,
         rtol, o.c.steps, o.c.nre, o.c.nje, o.c.nlu, o.c.nni, o.c.ncfn, o.c.netf, o.peak_omega,
         1e6 * median, 1e6 * times[0]);
  free(times);
  return 0;
}
