/* The freestanding target has no libc headers; zig's compiler_rt supplies these. */
#ifndef MINI_STRING_H
#define MINI_STRING_H
#include <stddef.h>
void *memcpy(void *dst, const void *src, size_t n);
void *memmove(void *dst, const void *src, size_t n);
void *memset(void *dst, int c, size_t n);
#endif
