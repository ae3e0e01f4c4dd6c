/* memcpy, memset, memcmp on hosted and freestanding builds alike. A freestanding target (the
 * LPC2294 build) has no <string.h>, but the compiler emits calls to these three anyway, so
 * the toolchain's run-time library (zig's compiler_rt) always provides them; declaring them
 * is all that is missing. */
#ifndef GP_STRING_H
#define GP_STRING_H

#include <stddef.h>

#if defined(__STDC_HOSTED__) && __STDC_HOSTED__
#include <string.h>
#else
void *memcpy(void *restrict dst, const void *restrict src, size_t n);
void *memset(void *dst, int c, size_t n);
int memcmp(const void *a, const void *b, size_t n);
#endif

#endif /* GP_STRING_H */
