// LHMAP_VECTOR_CLONES: a hot loop's function compiled for AVX-512 and AVX2 as well as the
// baseline x86-64, the clone picked once at load time by the CPU (GCC's and Clang's
// target_clones, through glibc's ifunc; docs/development.md, "Vector clones"). The build targets
// the baseline, whose SSE2 loops use a quarter or an eighth of a newer core's vector width.
//
// Every clone computes the same floats as the baseline: the loops' lanes are independent
// elements (the compilers vectorise no float reduction without -ffast-math), and the files that
// use the macro are compiled with -ffp-contract=off, because the AVX-512 and AVX2+FMA targets
// would otherwise fuse a * b + c into one rounding.
#pragma once

#if defined(__x86_64__) && defined(__linux__) && (defined(__GNUC__) || defined(__clang__)) && \
    !defined(LHMAP_NO_VECTOR_CLONES)
#define LHMAP_VECTOR_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define LHMAP_VECTOR_CLONES
#endif
