/*
 * replay.h: crane-sim --replay, the offline re-simulation of a recording (record/), with
 * the same CSV and JSON-lines outputs as a scripted run.
 */
#ifndef CRANE_SIM_REPLAY_H
#define CRANE_SIM_REPLAY_H

typedef struct {
    const char *path;        /* the recording */
    const char *csv_path;    /* NULL, a file or "-" */
    const char *events_path; /* NULL, a file or "-" */
    double rate;             /* CSV rows per simulated second, 0 = every step */
    int hash;                /* print the final state hash */
} sim_replay_options;

/* Re-simulates the whole intact part of the recording. Returns crane-sim's exit status:
 * 0, 1 (a stored hash did not match, or a write error), 2 (the file cannot be replayed). */
int sim_replay_main(const sim_replay_options *o);

#endif
