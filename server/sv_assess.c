/*
 * sv_assess.c: the live assessment of a session. The examiner (assess/) is created with
 * the session from the rules in its scenario, sees every physics step after its events
 * were sent and every hand signal the session relays, and its deductions become
 * PEV_DEDUCTION events to every member, stamped with the step they are for; they are
 * recorded like every event, so a recording carries its score. When the session ends the
 * last deductions (time, completion, a STOP never obeyed) and PEV_SCORE go out, once.
 * Nothing here allocates after sv_assess_start().
 */
#include "server_local.h"

#include <inttypes.h>
#include <stdio.h>
#include <string.h>

int sv_assess_start(sv_session *s, char *err, size_t errlen)
{
    as_rules rules;
    int rc = assess_rules_parse(&rules, s->sc, s->json, s->json_len, s->path, err, errlen);
    if (rc != 0)
        return rc;
    s->exam = assess_create(s->sc, &rules);
    if (!s->exam) {
        snprintf(err, errlen, "%s: out of memory creating the assessment", s->path);
        return SIM_ENOMEM;
    }
    return 0;
}

int sv_assess_signal_number(const char *b)
{
    char name[SIM_ID_LEN];
    size_t n = strcspn(b, " ");
    if (n >= sizeof name)
        return -1;
    memcpy(name, b, n);
    name[n] = '\0';
    return sim_signal_find(name);
}

void sv_assess_event(sv_session *s, const msg_event *ev)
{
    if (!s->exam || ev->type != PEV_SIGNAL)
        return;
    /* The number is in value too, but the name is what a recording's reader sees, so the
     * live and the offline examiner read the same field. */
    int sig = sv_assess_signal_number(ev->b);
    if (sig >= 0)
        assess_signal(s->exam, ev->tick, sig);
}

/* Sends the deductions not sent yet. */
static void send_new(sv_server *srv, sv_session *s)
{
    int n = 0;
    const as_deduction *d = assess_deductions(s->exam, &n);
    for (; s->exam_sent < n; s->exam_sent++) {
        const as_deduction *x = &d[s->exam_sent];
        sv_session_emit_at(srv, s, (uint32_t)x->tick, PEV_DEDUCTION, assess_kind_name(x->kind),
                           x->text, x->point, x->points);
    }
}

void sv_assess_after_step(sv_server *srv, sv_session *s)
{
    if (!s->exam || s->exam_finished)
        return;
    if (assess_step(s->exam, s->w) > 0)
        send_new(srv, s);
}

void sv_assess_finish(sv_server *srv, sv_session *s)
{
    if (!s->exam || s->exam_finished)
        return;
    assess_finish(s->exam, s->w);
    send_new(srv, s);
    s->exam_finished = 1;
    char b[64];
    snprintf(b, sizeof b, "%d deductions", s->exam_sent);
    double score = assess_score(s->exam);
    sv_session_emit(srv, s, PEV_SCORE, assess_passed(s->exam) ? "pass" : "fail", b, v3(0, 0, 0),
                    score);
    fprintf(stderr, "session %" PRIu32 ": score %.1f of %.0f (%s), %d deductions\n", s->id, score,
            assess_rules(s->exam)->max_points, assess_passed(s->exam) ? "pass" : "fail",
            s->exam_sent);
}
