/*
 * cl_interp.c: the interpolation buffer and the server clock estimate, shared by the
 * headless bot and the windowed client.
 *
 * Clock: every accepted snapshot gives a sample of offset = local arrival - server time.
 * The estimate follows the low envelope of the samples (quickly down, slowly up), since
 * the earliest arrivals are the ones with the least queueing; a jump of more than a second
 * (a stall, a reconnect) resynchronises at once, and so does the first view after a paused
 * one, since the server's clock stood still for a time nobody measured. The jitter is RFC
 * 3550's running mean of |transit difference| between consecutive snapshots (a resync's
 * sample is no jitter: a 30 s pause taken as one would make the delay seconds long), and
 * the snapshot interval a running mean in server time, so that lost snapshots widen it.
 *
 * Pause: while the newest view is paused the server's time stands at that view's time, so
 * the estimate stops there, and the render time goes up to that view and holds it (no
 * extrapolation). A state that changes while paused keeps its tick: cl_interp_replace()
 * puts it in place of the newest view instead of adding a view of the same time.
 *
 * Render time = (local now - offset) - delay. The delay follows its target max(delay_min,
 * 2 interval + 2 jitter) (with two intervals of margin the two snapshots around the render
 * time have normally arrived, even when one was lost) at most DELAY_SLEW seconds per
 * second: the render time then runs between 0.9 and 1.1 times as fast as the clock while
 * the delay adapts, instead of freezing for the 10-20 ms a lost snapshot adds to the target
 * at once (measured at 5 % loss: 18 ms holds, seen as a hitch of the load). The render time
 * never goes backwards either, so a slowly rising offset slows the picture for a moment
 * rather than rewinding it, and neither does a resync: the buffer only ever gets newer
 * views, so a render time that holds until the clock has caught up is always one of them.
 */
#include "client.h"

#include <math.h>
#include <string.h>

#define CLOCK_RESYNC_S 1.0
#define OFFSET_DOWN 0.25 /* share of a lower sample taken at once */
#define OFFSET_UP 0.02   /* share of a higher sample */
#define DELAY_SLEW 0.1   /* seconds of delay change per second, at most */

void cl_interp_init(cl_interp *ip, double delay_min_s, double extrap_max_s)
{
    memset(ip, 0, sizeof *ip);
    ip->delay_min = delay_min_s > 0 ? delay_min_s : 0.1;
    ip->extrap_max = extrap_max_s < 0 ? 0.25 : extrap_max_s;
    ip->last_render = -INFINITY;
}

void cl_interp_clear(cl_interp *ip)
{
    cl_interp_init(ip, ip->delay_min, ip->extrap_max);
}

static int newest_slot(const cl_interp *ip)
{
    return (ip->head + CL_INTERP_CAP - 1) % CL_INTERP_CAP;
}

/* One clock sample; resync: take it as the offset whatever it says. */
static void clock_sample(cl_interp *ip, double server_t, double arrival_t, int resync)
{
    double sample = arrival_t - server_t;
    if (!ip->have_clock) {
        ip->have_clock = 1;
        ip->offset = sample;
        ip->last_arrival = arrival_t;
        ip->last_server_t = server_t;
        return;
    }
    double diff = sample - ip->offset;
    resync = resync || fabs(diff) > CLOCK_RESYNC_S;
    if (server_t > ip->last_server_t) {
        if (!resync) {
            double d = (arrival_t - ip->last_arrival) - (server_t - ip->last_server_t);
            ip->jitter += (fabs(d) - ip->jitter) / 16.0;
        }
        double iv = server_t - ip->last_server_t;
        ip->interval = ip->interval > 0 ? ip->interval + (iv - ip->interval) / 8.0 : iv;
        ip->last_arrival = arrival_t;
        ip->last_server_t = server_t;
    }
    if (resync) {
        ip->offset = sample;
        ip->delay = 0; /* the next sample takes its target at once */
        ip->resyncs++;
    } else {
        ip->offset += diff * (diff < 0 ? OFFSET_DOWN : OFFSET_UP);
    }
}

void cl_interp_clock(cl_interp *ip, double server_t, double arrival_t)
{
    clock_sample(ip, server_t, arrival_t, 0);
}

int cl_interp_push(cl_interp *ip, const proto_view *v, double server_t, double arrival_t)
{
    int after_pause = 0;
    if (ip->count > 0) {
        int newest = newest_slot(ip);
        if (!(server_t > ip->server_t[newest]))
            return 0;
        after_pause = ip->view[newest].paused;
    }
    clock_sample(ip, server_t, arrival_t, after_pause);
    ip->view[ip->head] = *v;
    ip->server_t[ip->head] = server_t;
    ip->head = (ip->head + 1) % CL_INTERP_CAP;
    if (ip->count < CL_INTERP_CAP)
        ip->count++;
    return 1;
}

int cl_interp_replace(cl_interp *ip, const proto_view *v, double server_t)
{
    if (ip->count == 0)
        return 0;
    int newest = newest_slot(ip);
    if (ip->server_t[newest] != server_t)
        return 0;
    ip->view[newest] = *v;
    return 1;
}

/* The clock's estimate, not held by a pause. */
static double clock_now(const cl_interp *ip, double now)
{
    return ip->have_clock ? now - ip->offset : 0.0;
}

double cl_interp_server_now(const cl_interp *ip, double now)
{
    double t = clock_now(ip, now);
    if (ip->count > 0) {
        int newest = newest_slot(ip);
        if (ip->view[newest].paused && t > ip->server_t[newest])
            t = ip->server_t[newest];
    }
    return t;
}

/* What the delay should be: two snapshot intervals and two jitters, at least delay_min. */
static double delay_target(const cl_interp *ip)
{
    double d = 2.0 * ip->interval + 2.0 * ip->jitter;
    return d > ip->delay_min ? d : ip->delay_min;
}

double cl_interp_delay(const cl_interp *ip)
{
    return ip->delay > 0 ? ip->delay : delay_target(ip);
}

/* Moves the delay towards its target by at most DELAY_SLEW per second of local time. */
static void delay_follow(cl_interp *ip, double now)
{
    double target = delay_target(ip);
    if (!(ip->delay > 0) || !(now > ip->last_now)) {
        if (!(ip->delay > 0))
            ip->delay = target;
        ip->last_now = now;
        return;
    }
    double step = DELAY_SLEW * (now - ip->last_now), d = target - ip->delay;
    ip->delay += d > step ? step : d < -step ? -step : d;
    ip->last_now = now;
}

static double lerp(double a, double b, double u)
{
    return a + (b - a) * u;
}

static vec3 vlerp(vec3 a, vec3 b, double u)
{
    return v3(lerp(a.x, b.x, u), lerp(a.y, b.y, u), lerp(a.z, b.z, u));
}

static quat qnormalize(quat q)
{
    double n = sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    if (!(n > 1e-12)) {
        quat id = {1, 0, 0, 0};
        return id;
    }
    quat r = {q.w / n, q.x / n, q.y / n, q.z / n};
    return r;
}

/* Normalised lerp on the short arc: within a snapshot interval the rotation is small, and
 * nlerp's speed error there is far below the 16-bit quantisation. */
static quat qnlerp(quat a, quat b, double u)
{
    double dot = a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
    double s = dot < 0 ? -1.0 : 1.0;
    quat r = {lerp(a.w, s * b.w, u), lerp(a.x, s * b.x, u), lerp(a.y, s * b.y, u),
              lerp(a.z, s * b.z, u)};
    return qnormalize(r);
}

/* q advanced by the world-frame angular velocity w for h seconds: q + h/2 (0, w) q. */
static quat qintegrate(quat q, vec3 w, double h)
{
    double hw = 0.5 * h;
    quat d = {-w.x * q.x - w.y * q.y - w.z * q.z, w.x * q.w + w.y * q.z - w.z * q.y,
              w.y * q.w + w.z * q.x - w.x * q.z, w.z * q.w + w.x * q.y - w.y * q.x};
    quat r = {q.w + hw * d.w, q.x + hw * d.x, q.y + hw * d.y, q.z + hw * d.z};
    return qnormalize(r);
}

void cl_interp_blend(const proto_view *a, double ta, const proto_view *b, double tb, double t,
                     double extrap_max, proto_view *out)
{
    if (t >= tb || !(tb > ta)) {
        *out = *b;
        double h = t - tb;
        if (h > extrap_max)
            h = extrap_max;
        if (!(h > 0) || b->paused)
            return;
        for (int c = 0; c < SIM_MAX_CRANES; c++)
            for (int k = 0; k < SIM_MAX_AXES; k++)
                out->q[c][k] = b->q[c][k] + b->qd[c][k] * h;
        for (int i = 0; i < SIM_MAX_BODIES; i++) {
            out->x[i] =
                v3(b->x[i].x + b->v[i].x * h, b->x[i].y + b->v[i].y * h, b->x[i].z + b->v[i].z * h);
            out->q_body[i] = qintegrate(b->q_body[i], b->w[i], h);
        }
        return;
    }
    double u = (t - ta) / (tb - ta);
    if (u < 0)
        u = 0;
    *out = *b;
    for (int c = 0; c < SIM_MAX_CRANES; c++) {
        for (int k = 0; k < SIM_MAX_AXES; k++) {
            out->q[c][k] = lerp(a->q[c][k], b->q[c][k], u);
            out->qd[c][k] = lerp(a->qd[c][k], b->qd[c][k], u);
        }
        out->capacity_pct[c] = lerp(a->capacity_pct[c], b->capacity_pct[c], u);
        if (u < 0.5)
            out->crane_flags[c] = a->crane_flags[c];
    }
    for (int i = 0; i < SIM_MAX_BODIES; i++) {
        out->x[i] = vlerp(a->x[i], b->x[i], u);
        out->v[i] = vlerp(a->v[i], b->v[i], u);
        out->w[i] = vlerp(a->w[i], b->w[i], u);
        out->q_body[i] = qnlerp(a->q_body[i], b->q_body[i], u);
    }
    for (int r = 0; r < SIM_MAX_ROPES; r++) {
        out->tension_n[r] = lerp(a->tension_n[r], b->tension_n[r], u);
        out->length0_m[r] = lerp(a->length0_m[r], b->length0_m[r], u);
    }
    out->wind_mps = lerp(a->wind_mps, b->wind_mps, u);
}

int cl_interp_sample(cl_interp *ip, double now, proto_view *out, double *render_t)
{
    if (ip->count == 0)
        return CL_ENODATA;
    int newest = newest_slot(ip);
    int oldest = (ip->head + CL_INTERP_CAP - ip->count) % CL_INTERP_CAP;
    delay_follow(ip, now);
    /* The clock's own estimate, not the paused one: the render time must reach the paused
     * view (its `paused` and its state) while the server stands still. */
    double rt = clock_now(ip, now) - ip->delay;
    if (rt < ip->last_render)
        rt = ip->last_render;
    /* Paused: nothing moves past the newest view, so the render time stops at it (or where
     * it already was, when the view came after an extrapolation past its time). */
    double limit = ip->server_t[newest] + (ip->view[newest].paused ? 0.0 : ip->extrap_max);
    if (limit < ip->last_render)
        limit = ip->last_render;
    if (rt > limit)
        rt = limit;
    ip->last_render = rt;
    if (render_t)
        *render_t = rt;
    ip->samples++;
    if (rt > ip->server_t[newest])
        ip->extrapolated++;

    if (rt <= ip->server_t[oldest]) {
        *out = ip->view[oldest];
        return 0;
    }
    /* Newest first: the render time is normally within the last few views. */
    for (int n = 0; n < ip->count; n++) {
        int i = (newest + CL_INTERP_CAP - n) % CL_INTERP_CAP;
        if (ip->server_t[i] <= rt) {
            if (n == 0) {
                cl_interp_blend(&ip->view[i], ip->server_t[i], &ip->view[i], ip->server_t[i], rt,
                                ip->extrap_max, out);
            } else {
                int j = (i + 1) % CL_INTERP_CAP;
                cl_interp_blend(&ip->view[i], ip->server_t[i], &ip->view[j], ip->server_t[j], rt,
                                ip->extrap_max, out);
            }
            return 0;
        }
    }
    *out = ip->view[oldest];
    return 0;
}
