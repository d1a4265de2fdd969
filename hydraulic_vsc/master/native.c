/* The stepping loop's exchanges in C, for systems whose every connection is a Real: the same FMI calls, in the
 * same order and with the same values, as master/stepping.py makes, without the Python between them.
 *
 * A plan is a list of operations over one array of doubles, `values`: the exchange's columns, then one slot per
 * signal, which the caller fills for each exchange point (signals are Python functions of t). An exchange point
 * k runs the plan's exchange operations (set an FMU's driven inputs, read again the outputs the plan names),
 * records the row, then, unless k is the last, the steps and the reads after them. It stops at the first call
 * whose status is worse than warning, the first value read that is not finite and the first FMI 3.0 doStep
 * asking to end or returning early, and says where: the caller, in Python, does what stepping.py does then.
 *
 * Compiled with -ffp-contract=off: a scaled connection's factor * x + offset rounds as Python's does. */
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <string.h>

enum { SET = 0, GET = 1, STEP = 2 };
enum { DONE = 0, STATUS = 1, NOT_FINITE = 2, RETURNED = 3 };
#define WARNING 1

typedef int (*get2_t)(void *, const unsigned *, size_t, double *);
typedef int (*get3_t)(void *, const unsigned *, size_t, double *, size_t);
typedef int (*set2_t)(void *, const unsigned *, size_t, const double *);
typedef int (*set3_t)(void *, const unsigned *, size_t, const double *, size_t);
typedef int (*step2_t)(void *, double, double, int);
typedef int (*step3_t)(void *, double, double, bool, bool *, bool *, bool *, double *);

typedef struct {
    int kind;              /* SET, GET or STEP */
    int fmi3;
    void *function;        /* the FMI function: fmi2/3 Get/Set Real/Float64, DoStep */
    void *instance;
    const unsigned *vrs;
    size_t n;
    double *buffer;        /* SET: the values set; GET: the values read */
    const long *columns;   /* SET: each value's source column; GET: each value's column */
    const long *inputs;    /* SET: the column of each input, which records what was set */
    const double *factor;  /* SET: NULL, or each value's factor and offset (a scaled connection) */
    const double *offset;
    const bool *scaled;
    bool flags[3];         /* STEP, FMI 3.0: event handling needed, terminate, early return */
    double last;           /* STEP, FMI 3.0: last successful time */
} op_t;

typedef struct {
    const op_t *ops;
    long exchange, steps, after;   /* the counts of the three parts of the plan, in that order */
    double *values;
    long width;                    /* the recorded columns: values[0 .. width) */
    const double *signals;         /* per exchange point of the segment, one value per signal slot */
    long n_signals;
} plan_t;

static int run_op(op_t *op, double *values, double t, double h, long *status) {
    int s = 0;
    switch (op->kind) {
    case SET:
        for (size_t i = 0; i < op->n; i++) {
            double x = values[op->columns[i]];
            if (op->scaled && op->scaled[i]) x = op->factor[i] * x + op->offset[i];
            op->buffer[i] = x;
        }
        s = op->fmi3 ? ((set3_t)op->function)(op->instance, op->vrs, op->n, op->buffer, op->n)
                     : ((set2_t)op->function)(op->instance, op->vrs, op->n, op->buffer);
        if (s > WARNING) break;
        for (size_t i = 0; i < op->n; i++) values[op->inputs[i]] = op->buffer[i];
        return DONE;
    case GET:
        s = op->fmi3 ? ((get3_t)op->function)(op->instance, op->vrs, op->n, op->buffer, op->n)
                     : ((get2_t)op->function)(op->instance, op->vrs, op->n, op->buffer);
        if (s > WARNING) break;
        for (size_t i = 0; i < op->n; i++) values[op->columns[i]] = op->buffer[i];
        for (size_t i = 0; i < op->n; i++)
            if (!isfinite(op->buffer[i])) return NOT_FINITE;
        return DONE;
    case STEP:
        if (op->fmi3) {
            s = ((step3_t)op->function)(op->instance, t, h, true, &op->flags[0], &op->flags[1], &op->flags[2],
                                        &op->last);
            if (s <= WARNING && (op->flags[1] || op->flags[2])) { *status = s; return RETURNED; }
        } else {
            s = ((step2_t)op->function)(op->instance, t, h, 1);
        }
        if (s > WARNING) break;
        return DONE;
    }
    *status = s;
    return STATUS;
}

/* Exchange points k0 .. k1 - 1 (of 0 .. n) at t = t0 + k h, rows into rows[k * width ...]; the plan has a STEP
 * for every FMU. Returns DONE, or what stopped it with where[0] = the exchange point, where[1] = the operation,
 * where[2] = the status. */
int hvsc_exchanges(plan_t *plan, long k0, long k1, long n, double t0, double h, double *rows, long *where) {
    long total = plan->exchange + plan->steps + plan->after, width = plan->width;
    double *values = plan->values;
    for (long k = k0; k < k1; k++) {
        double t = t0 + k * h;
        long status = 0;
        int got;
        if (plan->n_signals)
            memcpy(values + width, plan->signals + (k - k0) * plan->n_signals, plan->n_signals * sizeof(double));
        for (long i = 0; i < total; i++) {
            if (i == plan->exchange) {
                memcpy(rows + k * width, values, width * sizeof(double));
                if (k == n) return DONE;
            }
            got = run_op((op_t *)&plan->ops[i], values, t, h, &status);
            if (got != DONE) {
                where[0] = k; where[1] = i; where[2] = status;
                return got;
            }
        }
    }
    return DONE;
}

/* The operation `i` of the plan `count` times at t, for bench's cost of an FMI call made from C; its last
 * status worse than warning, else 0. */
int hvsc_repeat(plan_t *plan, long i, long count, double t, double h) {
    long status = 0;
    for (long c = 0; c < count; c++)
        if (run_op((op_t *)&plan->ops[i], plan->values, t, h, &status) != DONE) return (int)status;
    return 0;
}
