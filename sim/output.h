/*
 * output.h: what crane-sim writes while it runs: the CSV time history and the JSON-lines
 * event stream. Kept apart from main.c so that the column list and the event layout, which
 * tools and tests rely on (docs/crane-sim.md), live in one short file.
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

/* Writes a world event as one JSON line, t being its simulation time (s). */
int out_event_json(FILE *f, const sim_event *e, double t);

/* Writes a script's hand signal as one JSON line of type "signal". */
int out_signal_json(FILE *f, const script_cmd *sig, uint64_t tick, double t);

/* Formats an event as a short human-readable text (for the --summary list). */
void out_event_text(char *buf, size_t n, const sim_event *e, double t);


#endif
