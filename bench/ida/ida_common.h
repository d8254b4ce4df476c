/* What ida_stiff.c and ida_frms.c share: IDA's work counters read in one place, and the
 * clock and median of the timing loops. Header-only (static functions), included by both. */
#ifndef IDA_COMMON_H
#define IDA_COMMON_H

#include <ida/ida.h>
#include <stdlib.h>
#include <time.h>

/* IDA's counters, named as in the tables: steps, nre, nje, nlu, netf, nni, ncfn. */
typedef struct {
  long steps, nre, nje, nlu, netf, nni, ncfn;
} Counts;

static Counts read_counts(void *mem) {
  Counts c;
  IDAGetNumSteps(mem, &c.steps);
  IDAGetNumResEvals(mem, &c.nre);
  IDAGetNumJacEvals(mem, &c.nje);
  IDAGetNumLinSolvSetups(mem, &c.nlu);
  IDAGetNumErrTestFails(mem, &c.netf);
  IDAGetNumNonlinSolvIters(mem, &c.nni);
  IDAGetNumNonlinSolvConvFails(mem, &c.ncfn);
  return c;
}

static double now_seconds(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Sorts `times` (length reps >= 1) and returns their median; times[0] is then the least. */
static double sorted_median(double *times, int reps) {
  qsort(times, (size_t)reps, sizeof(double), cmp_double);
  return reps % 2 ? times[reps / 2] : 0.5 * (times[reps / 2 - 1] + times[reps / 2]);
}

#endif
