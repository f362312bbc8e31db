/*
 * test_client_core.c: the parts of the client core that need no server: the baseline
 * ring, interpolation and extrapolation, the adaptive delay, and the quantities the CSV
 * derives from a view (checked against the simulation's own).
 */
#include "client.h"
#include "harness.h"

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SCENARIO CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.json"

static void the_ring_keeps_the_last_64_ticks(void **state)
{
    (void)state;
    static cl_ring r;
    cl_ring_clear(&r);
    static proto_state st;
    memset(&st, 0, sizeof st);
    for (uint32_t t = 1; t <= 70; t++) {
        st.tick = 2 * t;
        st.wind_dmps = (int16_t)t;
        cl_ring_put(&r, &st);
    }
    for (uint32_t t = 1; t <= 6; t++)
        assert_null(cl_ring_find(&r, 2 * t));
    for (uint32_t t = 7; t <= 70; t++) {
        const proto_state *f = cl_ring_find(&r, 2 * t);
        assert_non_null(f);
        assert_int_equal(f->wind_dmps, (int16_t)t);
    }
    assert_null(cl_ring_find(&r, 3));
}

static void moving_view(proto_view *v, double t)
{
    memset(v, 0, sizeof *v);
    v->n_cranes = 1;
    v->n_bodies = 1;
    v->q[0][0] = 0.1 * t;
    v->qd[0][0] = 0.1;
    v->x[0] = v3(t, 2.0 * t, 3.0);
    v->v[0] = v3(1.0, 2.0, 0.0);
    /* Turning about z at 0.5 rad/s. */
    v->q_body[0] = (quat){cos(0.25 * t), 0, 0, sin(0.25 * t)};
    v->w[0] = v3(0, 0, 0.5);
}

static void views_are_interpolated_linearly_and_extrapolated_at_most_250_ms(void **state)
{
    (void)state;
    proto_view a, b, out;
    moving_view(&a, 1.0);
    moving_view(&b, 1.05);
    cl_interp_blend(&a, 1.0, &b, 1.05, 1.02, 0.25, &out);
    assert_near_lt(out.x[0].x, 1.02, 1e-12);
    assert_near_lt(out.x[0].y, 2.04, 1e-12);
    assert_near_lt(out.q[0][0], 0.102, 1e-12);
    assert_near_lt(out.q_body[0].z, sin(0.25 * 1.02), 1e-4);
    /* 0.1 s past b: extrapolated with the rates; 1 s past: held at 0.25 s. */
    cl_interp_blend(&a, 1.0, &b, 1.05, 1.15, 0.25, &out);
    assert_near_lt(out.x[0].x, 1.15, 1e-12);
    assert_near_lt(out.q_body[0].z, sin(0.25 * 1.15), 1e-3);
    cl_interp_blend(&a, 1.0, &b, 1.05, 2.05, 0.25, &out);
    assert_near_lt(out.x[0].x, 1.30, 1e-12);
    /* Orientations take the short arc even when the signs differ. */
    b.q_body[0] = (quat){-b.q_body[0].w, -b.q_body[0].x, -b.q_body[0].y, -b.q_body[0].z};
    cl_interp_blend(&a, 1.0, &b, 1.05, 1.025, 0.25, &out);
    double dot = fabs(out.q_body[0].w * cos(0.25 * 1.025) + out.q_body[0].z * sin(0.25 * 1.025));
    assert_gt(dot, 1 - 1e-6);
}

static void the_render_time_trails_the_server_by_an_adaptive_delay(void **state)
{
    (void)state;
    static cl_interp ip;
    cl_interp_init(&ip, 0.1, 0.25);
    proto_view v, out;
    uint64_t s = 12345;
    /* 20 Hz snapshots, 10 ms transit: the delay stays at its 100 ms floor. */
    double t = 0;
    for (int i = 0; i < 60; i++, t += 0.05) {
        moving_view(&v, t);
        assert_int_equal(cl_interp_push(&ip, &v, t, t + 0.01), 1);
    }
    double now = t - 0.05 + 0.01, rt = 0;
    assert_int_equal(cl_interp_sample(&ip, now, &out, &rt), 0);
    assert_near_lt(cl_interp_delay(&ip), 0.1, 1e-9);
    assert_near_lt(rt, t - 0.05 - 0.1, 1e-6);
    assert_near_lt(out.x[0].x, rt, 1e-9);
    /* An old or repeated snapshot is ignored. */
    assert_int_equal(cl_interp_push(&ip, &v, t - 0.05, now), 0);
    /* 30 ms of jitter widens the delay; the render time never goes back. */
    double last = rt;
    for (int i = 0; i < 200; i++, t += 0.05) {
        s = s * 6364136223846793005ull + 1442695040888963407ull;
        double j = 0.03 * ((double)(s >> 11) / 9007199254740992.0 * 2.0 - 1.0);
        moving_view(&v, t);
        cl_interp_push(&ip, &v, t, t + 0.1 + j);
        assert_int_equal(cl_interp_sample(&ip, t + 0.1 + j, &out, &rt), 0);
        assert_ge(rt, last);
        last = rt;
    }
    fprintf(stderr, "delay with +-30 ms jitter at 20 Hz: %.0f ms (jitter estimate %.1f ms)\n",
            1000 * cl_interp_delay(&ip), 1000 * ip.jitter);
    assert_gt(cl_interp_delay(&ip), 0.12);
    assert_lt(cl_interp_delay(&ip), 0.25);
    /* No snapshots for a second: extrapolation stops 250 ms past the newest. */
    double newest = t - 0.05;
    cl_interp_sample(&ip, t + 1.0, &out, &rt);
    assert_near_lt(rt, newest + 0.25, 1e-9);
}

/* 20 Hz snapshots with a fixed 10 ms transit, every twentieth lost, sampled every 10 ms
 * (a 100 Hz frame rate): each lost snapshot widens the delay's target, and the render time
 * must still advance 10 ms +- 10 % every frame (the delay moves at most 0.1 s per second)
 * instead of standing still while the delay jumps. The target is reached in the end. */
static void a_lost_snapshot_slows_the_render_time_but_never_stops_it(void **state)
{
    (void)state;
    static cl_interp ip;
    cl_interp_init(&ip, 0.1, 0.25);
    proto_view v, out;
    double rt = 0, last = -1, worst = 0, delay_max = 0;
    int frames = 0;
    for (int k = 0; k < 400; k++) { /* 20 s of server time */
        double t = 0.05 * k;
        if (k % 20 != 19) {
            moving_view(&v, t);
            cl_interp_push(&ip, &v, t, t + 0.01);
        }
        for (int f = 0; f < 5; f++) {
            double now = t + 0.01 + 0.01 * f;
            assert_int_equal(cl_interp_sample(&ip, now, &out, &rt), 0);
            if (last >= 0 && k >= 20) {
                worst = fmax(worst, fabs((rt - last) - 0.01));
                frames++;
            }
            last = rt;
            delay_max = fmax(delay_max, cl_interp_delay(&ip));
        }
    }
    fprintf(stderr,
            "20 Hz, 5 %% lost: %d frames, render step off 10 ms by at most %.3f ms; delay up to "
            "%.1f ms\n",
            frames, 1000 * worst, 1000 * delay_max);
    assert_int_gt(frames, 1800);
    assert_le(worst, 0.001 + 1e-9); /* 10 % of a 10 ms frame */
    assert_gt(delay_max, 0.1);      /* the losses did widen it */
}

/* 20 Hz views with a 10 ms transit until server time t_pause; the last one is then changed
 * in place to paused (the server's tick stands still), the buffer is sampled through a
 * pause of pause_s, and views come again from t_pause + 0.05 on. */
static void pause_and_resume(double pause_s)
{
    static cl_interp ip;
    cl_interp_init(&ip, 0.1, 0.25);
    proto_view v, out;
    double rt = 0, last = -INFINITY, t = 0, t_pause = 2.0;
    for (; t <= t_pause + 1e-9; t += 0.05) {
        moving_view(&v, t);
        assert_int_equal(cl_interp_push(&ip, &v, t, t + 0.01), 1);
        assert_int_equal(cl_interp_sample(&ip, t + 0.01, &out, &rt), 0);
        assert_ge(rt, last);
        last = rt;
    }
    t -= 0.05;
    assert_near_lt(t, t_pause, 1e-9);
    /* The same tick again, changed: it replaces the newest view; an add is refused. */
    moving_view(&v, t);
    v.paused = 1;
    v.wind_mps = 7.0;
    int count = ip.count;
    assert_int_equal(cl_interp_replace(&ip, &v, t - 0.05), 0);
    assert_int_equal(cl_interp_push(&ip, &v, t, t + 0.02), 0);
    assert_int_equal(cl_interp_replace(&ip, &v, t), 1);
    assert_int_equal(ip.count, count);
    uint64_t extrap = ip.extrapolated;
    uint32_t resyncs = ip.resyncs;
    /* Paused: the render time goes up to the paused view and holds it; no extrapolation,
     * and the server clock estimate stands at the paused time. */
    double now = t + 0.02, end = t + 0.01 + pause_s;
    for (; now < end; now += 0.01) {
        assert_int_equal(cl_interp_sample(&ip, now, &out, &rt), 0);
        assert_ge(rt, last);
        assert_le(rt, t);
        last = rt;
        assert_le(cl_interp_server_now(&ip, now), t);
        if (now > t + 0.01 + 0.2) { /* the delay (0.1 s) and a view's interval have passed */
            assert_dbl_eq(rt, t);
            assert_int_equal(out.paused, 1);
            assert_dbl_eq(out.wind_mps, 7.0);
            assert_dbl_eq(out.x[0].x, v.x[0].x);
        }
    }
    assert_int_equal(ip.extrapolated, extrap);
    /* Resumed: the first view resynchronises the clock (once), the pause is not taken for
     * jitter, the render time never goes back and is soon the delay behind again. */
    double arrival = end;
    for (int k = 1; k <= 40; k++, arrival += 0.05) {
        double ts = t_pause + 0.05 * k;
        moving_view(&v, ts);
        assert_int_equal(cl_interp_push(&ip, &v, ts, arrival), 1);
        for (int f = 0; f < 5; f++) {
            assert_int_equal(cl_interp_sample(&ip, arrival + 0.01 * f, &out, &rt), 0);
            assert_ge(rt, last);
            last = rt;
        }
        if (k == 1) {
            assert_int_equal(ip.resyncs, resyncs + 1);
            assert_near_lt(cl_interp_server_now(&ip, arrival), ts, 1e-9);
        }
    }
    fprintf(stderr,
            "pause of %.1f s: jitter %.2f ms, delay %.1f ms, render %.4f s at server %.4f s\n",
            pause_s, 1000 * ip.jitter, 1000 * cl_interp_delay(&ip), rt,
            cl_interp_server_now(&ip, arrival - 0.05 + 0.04));
    assert_int_equal(ip.resyncs, resyncs + 1);
    assert_lt(ip.jitter, 0.001);
    assert_lt(cl_interp_delay(&ip), 0.11);
    assert_int_equal(out.paused, 0);
    assert_near_lt(rt, cl_interp_server_now(&ip, arrival - 0.05 + 0.04) - 0.1, 0.01);
}

static void a_state_changed_in_place_holds_the_render_time_until_the_resume(void **state)
{
    (void)state;
    pause_and_resume(30.0); /* longer than the 1 s resync threshold */
    pause_and_resume(0.5);  /* shorter: the resume resynchronises all the same */
}

static void hook_and_radius_from_a_view_match_the_simulation(void **state)
{
    (void)state;
    static scenario sc;
    char err[512];
    assert_int_equal(scenario_load_file(&sc, SCENARIO, NULL, 0, NULL, err, sizeof err), 0);
    world *w = world_create(&sc);
    assert_non_null(w);
    world_inputs in;
    memset(&in, 0, sizeof in);
    in.crane[0].lever[0] = 0.5; /* slew */
    in.crane[0].lever[1] = 0.5; /* trolley */
    in.crane[0].lever[2] = -0.3;
    for (int i = 0; i < 240; i++)
        world_step(w, &in, sc.dt);
    static proto_state ps;
    static proto_view v;
    const world_state *st = world_get_state(w);
    proto_state_from_world(&ps, &sc, st, NULL);
    proto_state_to_view(&ps, &sc, &v);
    vec3 h = cl_view_hook(&sc, &v, 0, st->t), hw = world_hook_position(w, 0);
    double r = cl_view_radius(&sc, &v, 0, st->t);
    fprintf(stderr, "radius %.4f (world %.4f), hook (%.3f %.3f %.3f) (world %.3f %.3f %.3f)\n", r,
            st->crane[0].radius_m, h.x, h.y, h.z, hw.x, hw.y, hw.z);
    assert_near_lt(r, st->crane[0].radius_m, 2e-3);
    assert_near_lt(h.x, hw.x, 2e-3);
    assert_near_lt(h.y, hw.y, 2e-3);
    assert_near_lt(h.z, hw.z, 2e-3);
    world_destroy(w);
}

static void events_are_written_as_json_lines_with_their_sequence(void **state)
{
    (void)state;
    char dir[256], path[300];
    assert_int_equal(it_tmpdir(dir, sizeof dir, "core"), 0);
    snprintf(path, sizeof path, "%s/ev.jsonl", dir);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    msg_event e;
    memset(&e, 0, sizeof e);
    e.seq = 7;
    e.tick = 240;
    e.type = PEV_SIM_BASE + EV_COLLISION;
    snprintf(e.a, sizeof e.a, "bundle");
    snprintf(e.b, sizeof e.b, "truck_\"cab\"");
    e.point = v3(1, 2, 3);
    e.value = 0.5;
    assert_int_equal(cl_event_json(f, &e, 1.0 / 120.0), 0);
    e.seq = 8;
    e.type = PEV_OPERATOR_LOST;
    snprintf(e.a, sizeof e.a, "TC1");
    e.b[0] = '\0';
    assert_int_equal(cl_event_json(f, &e, 1.0 / 120.0), 0);
    fclose(f);
    it_event ev[4];
    assert_int_equal(it_read_events(path, ev, 4), 2);
    assert_int_equal(ev[0].seq, 7);
    assert_int_equal(ev[0].tick, 240);
    assert_string_equal(ev[0].type, "collision");
    assert_string_equal(ev[0].b, "truck_\"cab\"");
    assert_that(ev[0].has_point, "the collision read back from %s has no point", path);
    assert_dbl_eq(ev[0].point[2], 3);
    assert_string_equal(ev[1].type, "operator_lost");
    char *text = it_read_file(path, NULL);
    assert_contains(text, "\"t\":2,");
    assert_contains(text, "\"speed_mps\":0.5");
    free(text);
    remove(path);
    remove(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_ring_keeps_the_last_64_ticks),
        cmocka_unit_test(views_are_interpolated_linearly_and_extrapolated_at_most_250_ms),
        cmocka_unit_test(the_render_time_trails_the_server_by_an_adaptive_delay),
        cmocka_unit_test(a_lost_snapshot_slows_the_render_time_but_never_stops_it),
        cmocka_unit_test(a_state_changed_in_place_holds_the_render_time_until_the_resume),
        cmocka_unit_test(hook_and_radius_from_a_view_match_the_simulation),
        cmocka_unit_test(events_are_written_as_json_lines_with_their_sequence),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
