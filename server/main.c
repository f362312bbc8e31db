/*
 * main.c: crane-server. Parses the command line and hands over to sv_run(); everything
 * else lives in server_core. See docs/server.md.
 */
#include "server.h"

#include <signal.h>
#include <stdio.h>

int main(int argc, char **argv)
{
    sv_config cfg;
    char err[512];
    sv_config_defaults(&cfg);
    int rc = sv_args_parse(&cfg, argc, argv, stdout, err, sizeof err);
    if (rc == 1)
        return SV_EXIT_OK;
    if (rc < 0) {
        fprintf(stderr, "crane-server: %s\n", err);
        return SV_EXIT_USAGE;
    }
    if (cfg.list_recordings)
        return sv_list_recordings(&cfg, stdout);
    if (cfg.debrief)
        return sv_debrief_main(&cfg, stdout);
    /* A recording that reaches a file size limit gets EFBIG from write() and stops; the
     * session goes on. The default action of SIGXFSZ would kill the server. */
    signal(SIGXFSZ, SIG_IGN);
    /* Line-buffered: tests read the listening/seat/ready lines as they come. */
    setvbuf(stdout, NULL, _IOLBF, 0);
    return sv_run(&cfg, stdout);
}
