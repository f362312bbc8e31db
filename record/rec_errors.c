/* rec_errors.c: the static texts of the REC_E* codes. */
#include "record.h"

const char *rec_strerror(int err)
{
    switch (err) {
#define REC_ERR_CASE(name, val, text)                                                              \
    case val:                                                                                      \
        return text;
        REC_ERRORS(REC_ERR_CASE)
#undef REC_ERR_CASE
    }
    return "unknown error";
}
