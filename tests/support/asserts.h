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

#endif
