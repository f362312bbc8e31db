/*
 * asserts.h: comparisons for the unit and validation tests that print both sides when they
 * fail (cmocka has none for doubles and none for signed inequalities; assert_in_range takes
 * uintmax_t). Each is written as if (!(a OP b)) fail, so a NaN fails every one of them.
 * Include after <cmocka.h>.
 */
#ifndef CRANE_TEST_ASSERTS_H
#define CRANE_TEST_ASSERTS_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#define assert_near(a, b, tol)                                                                     \
    do {                                                                                           \
        double a_ = (a), b_ = (b), t_ = (tol);                                                     \
        if (!(fabs(a_ - b_) <= t_))                                                                \
            fail_msg("%s = %.9g, %s = %.9g, |diff| %.3g > tol %.3g", #a, a_, #b, b_,               \
                     fabs(a_ - b_), t_);                                                           \
    } while (0)

#define assert_near_lt(a, b, tol)                                                                  \
    do {                                                                                           \
        double a_ = (a), b_ = (b), t_ = (tol);                                                     \
        if (!(fabs(a_ - b_) < t_))                                                                 \
            fail_msg("%s = %.9g, %s = %.9g, |diff| %.3g >= tol %.3g", #a, a_, #b, b_,              \
                     fabs(a_ - b_), t_);                                                           \
    } while (0)

#define assert_dbl_eq(a, b)                                                                        \
    do {                                                                                           \
        double a_ = (a), b_ = (b);                                                                 \
        if (!(a_ == b_))                                                                           \
            fail_msg("%s = %.17g != %s = %.17g", #a, a_, #b, b_);                                  \
    } while (0)

#define assert_dbl_ne(a, b)                                                                        \
    do {                                                                                           \
        double a_ = (a), b_ = (b);                                                                 \
        if (!(a_ != b_))                                                                           \
            fail_msg("%s = %.17g == %s = %.17g", #a, a_, #b, b_);                                  \
    } while (0)

#define assert_lt(a, b)                                                                            \
    do {                                                                                           \
        double a_ = (a), b_ = (b);                                                                 \
        if (!(a_ < b_))                                                                            \
            fail_msg("%s = %.9g >= %s = %.9g", #a, a_, #b, b_);                                    \
    } while (0)

#define assert_le(a, b)                                                                            \
    do {                                                                                           \
        double a_ = (a), b_ = (b);                                                                 \
        if (!(a_ <= b_))                                                                           \
            fail_msg("%s = %.9g > %s = %.9g", #a, a_, #b, b_);                                     \
    } while (0)

#define assert_gt(a, b)                                                                            \
    do {                                                                                           \
        double a_ = (a), b_ = (b);                                                                 \
        if (!(a_ > b_))                                                                            \
            fail_msg("%s = %.9g <= %s = %.9g", #a, a_, #b, b_);                                    \
    } while (0)

#define assert_ge(a, b)                                                                            \
    do {                                                                                           \
        double a_ = (a), b_ = (b);                                                                 \
        if (!(a_ >= b_))                                                                           \
            fail_msg("%s = %.9g < %s = %.9g", #a, a_, #b, b_);                                     \
    } while (0)

#define assert_int_le(a, b)                                                                        \
    do {                                                                                           \
        intmax_t a_ = (intmax_t)(a), b_ = (intmax_t)(b);                                           \
        if (!(a_ <= b_))                                                                           \
            fail_msg("%s = %jd > %s = %jd", #a, a_, #b, b_);                                       \
    } while (0)

#define assert_int_gt(a, b)                                                                        \
    do {                                                                                           \
        intmax_t a_ = (intmax_t)(a), b_ = (intmax_t)(b);                                           \
        if (!(a_ > b_))                                                                            \
            fail_msg("%s = %jd <= %s = %jd", #a, a_, #b, b_);                                      \
    } while (0)

#define assert_int_ge(a, b)                                                                        \
    do {                                                                                           \
        intmax_t a_ = (intmax_t)(a), b_ = (intmax_t)(b);                                           \
        if (!(a_ >= b_))                                                                           \
            fail_msg("%s = %jd < %s = %jd", #a, a_, #b, b_);                                       \
    } while (0)

#define assert_int_lt(a, b)                                                                        \
    do {                                                                                           \
        intmax_t a_ = (intmax_t)(a), b_ = (intmax_t)(b);                                           \
        if (!(a_ < b_))                                                                            \
            fail_msg("%s = %jd >= %s = %jd", #a, a_, #b, b_);                                      \
    } while (0)

/* a OP b for any comparison operator, as in assert_cmp(n, <=, max), both sides printed.
 * The sides are compared as long double, which holds every int64_t, uint64_t and double
 * exactly where its significand has 64 bits (x86-64), so integers and doubles mix safely. */
#define assert_cmp(a, op, b)                                                                       \
    do {                                                                                           \
        long double a_ = (long double)(a), b_ = (long double)(b);                                  \
        if (!(a_ op b_))                                                                           \
            fail_msg("%s = %.21Lg is not %s %s = %.21Lg", #a, a_, #op, #b, b_);                    \
    } while (0)

/* A finite double / a NaN, with the value printed when it is not. */
#define assert_finite(a)                                                                           \
    do {                                                                                           \
        double a_ = (a);                                                                           \
        if (!isfinite(a_))                                                                         \
            fail_msg("%s = %.9g is not finite", #a, a_);                                           \
    } while (0)

#define assert_nan(a)                                                                              \
    do {                                                                                           \
        double a_ = (a);                                                                           \
        if (!isnan(a_))                                                                            \
            fail_msg("%s = %.9g is not NaN", #a, a_);                                              \
    } while (0)

/* The string s starts with prefix / contains needle; both are printed when it does not. */
#define assert_prefix(s, prefix)                                                                   \
    do {                                                                                           \
        const char *s_ = (s), *p_ = (prefix);                                                      \
        if (strncmp(s_, p_, strlen(p_)) != 0)                                                      \
            fail_msg("%s = \"%s\" does not start with \"%s\"", #s, s_, p_);                        \
    } while (0)

#define assert_contains(s, needle)                                                                 \
    do {                                                                                           \
        const char *s_ = (s), *n_ = (needle);                                                      \
        if (!strstr(s_, n_))                                                                       \
            fail_msg("%s = \"%s\" does not contain \"%s\"", #s, s_, n_);                           \
    } while (0)

/* The string s does not contain needle; both are printed, with where it stands, when it
 * does. */
#define assert_not_contains(s, needle)                                                             \
    do {                                                                                           \
        const char *s_ = (s), *n_ = (needle), *at_ = strstr(s_, n_);                               \
        if (at_)                                                                                   \
            fail_msg("%s = \"%s\" contains \"%s\" at offset %td", #s, s_, n_, at_ - s_);           \
    } while (0)

/* A genuine boolean (a flag, a predicate's answer) with the context a reader needs when it
 * is false, as a printf format: assert_that(found, "%s has no entry in BAD[]", name). It
 * prints the condition and the context. */
#define assert_that(cond, ...)                                                                     \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            print_error("ERROR: %s is false: ", #cond);                                            \
            print_error(__VA_ARGS__);                                                              \
            print_error("\n");                                                                     \
            fail();                                                                                \
        }                                                                                          \
    } while (0)

/* The bits of mask are set in value; both are printed in hex when they are not. */
#define assert_bits_set(value, mask)                                                               \
    do {                                                                                           \
        uintmax_t v_ = (uintmax_t)(value), m_ = (uintmax_t)(mask);                                 \
        if ((v_ & m_) != m_)                                                                       \
            fail_msg("%s = %#jx lacks bits %#jx of %s", #value, v_, m_ & ~v_, #mask);              \
    } while (0)

#endif
