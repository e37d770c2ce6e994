/* Forced into every file of the fuzz build (-include). glibc's <complex.h> defines the C11
 * macro CMPLX only for GCC >= 4.7, and clang reports itself as GCC 4.2, so under clang CMPLX
 * is missing; clang has the same builtin. */
#if defined(__clang__) && !defined(CMPLX)
#define CMPLX(x, y) __builtin_complex((double)(x), (double)(y))
#endif
