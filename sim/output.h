/*
 * output.h: what crane-sim writes while it runs: the CSV time history and the JSON-lines
 * event stream. The columns and the event layout, which tools and tests rely on
 * (docs/crane-sim.md), are common/'s, shared with crane-client; this file writes them.
 */
#ifndef CRANE_SIM_OUTPUT_H
#define CRANE_SIM_OUTPUT_H

#include "sim.h"

#include <stdio.h>

/* Writes the CSV header line for the scenario: the stable columns of DESIGN.md first, then
 * the extra ones. Returns 0, or -1 when the stream reports an error. */
int out_csv_header(FILE *f, const scenario *s);

/* Writes one CSV row for the world's current state, in the order of out_csv_header().
 * Does not allocate. Returns 0, or -1 when the stream reports an error. */
int out_csv_row(FILE *f, const world *w);

/* Writes one event line of common's writer (sim_event_json()) and its newline. Returns 0,
 * or -1 when it does not fit or the stream reports an error. */
int out_event_line(FILE *f, const sim_event_line *e);

/* Writes a world event as one JSON line; its t is tick x dt. */
int out_event_json(FILE *f, const sim_event *e, double dt);

/* Who gives a script's signals: their events' "a", live and in recordings. */
#define OUT_SCRIPT_WHO "script"

/* A script's hand signal as the server relays one: its name, then " MOVE_SLOWLY" when the
 * modifier is on, then " to CRANE" when it is to one crane of s. The events' "b" and the
 * --summary text. */
void out_signal_words(char *buf, size_t n, const script_cmd *sig, const scenario *s);

/* Writes a script's hand signal as one JSON line of type "signal": a "script", b its words,
 * line its script line; its t is tick x dt. */
int out_signal_json(FILE *f, const script_cmd *sig, const scenario *s, uint64_t tick, double dt);

/* Formats an event as a short human-readable text (for the --summary list). */
void out_event_text(char *buf, size_t n, const sim_event *e, double t);

#endif
