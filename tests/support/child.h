/*
 * child.h: for the test and benchmark programs that fork servers and clients. A child
 * calls child_dies_with(getpid() of the parent, taken before fork()) first thing, so that
 * a killed or crashed test never leaves a crane-server or crane-client running.
 */
#ifndef CRANE_TEST_CHILD_H
#define CRANE_TEST_CHILD_H

#include <signal.h>
#include <sys/prctl.h>
#include <sys/types.h>
#include <unistd.h>

/* SIGKILL when the parent dies, and _exit(127) now if it already has (it died between the
 * fork and the prctl, so the signal will never come). */
static inline void child_dies_with(pid_t parent)
{
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent)
        _exit(127);
}

#endif
