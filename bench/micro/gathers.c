/* What a gather costs on this CPU, by width and element size: four independent chains of
 * gathers from an L1-resident table, so the figure is throughput, not latency.
 *
 *   gcc -O2 -mavx2 -mavx512f -mavx512vl -o /tmp/gathers bench/micro/gathers.c && /tmp/gathers
 *
 * (needs AVX-512; see docs/benchmarks.md, session 7, for the figures and what they mean for the
 * packet loop: the cost follows the number of elements, not their size, so two float voxels
 * that are x-neighbours cost half as much as one 64-bit element of a 512-bit gather.) */
#include <immintrin.h>
#include <stdio.h>
#include <time.h>

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + t.tv_nsec * 1e-9;
}

static float data[8192] __attribute__((aligned(64)));

int main(void) {
    for (int i = 0; i < 8192; i++) data[i] = i * 0.5f;
    const long n = 20000000;
    __m256i idx8[4];
    __m512i idx16[4];
    for (int k = 0; k < 4; k++) {
        int a[16];
        for (int j = 0; j < 16; j++) a[j] = (j * 37 + k * 101) % 4000;
        idx8[k] = _mm256_loadu_si256((void *)a);
        idx16[k] = _mm512_loadu_si512(a);
    }
    double t;
    __m256 acc[4] = {0};
    t = now();
    for (long i = 0; i < n; i++)
        for (int k = 0; k < 4; k++)
            acc[k] = _mm256_add_ps(acc[k], _mm256_i32gather_ps(data + (i & 7), idx8[k], 4));
    printf("ymm gather, 8 x 32-bit:  %.2f ns\n", (now() - t) / n / 4 * 1e9);
    __m256d accq[4] = {0};
    t = now();
    for (long i = 0; i < n; i++)
        for (int k = 0; k < 4; k++)
            accq[k] = _mm256_add_pd(accq[k], _mm256_i32gather_pd((double *)(data + (i & 7)),
                                                                 _mm256_castsi256_si128(idx8[k]), 4));
    printf("ymm gather, 4 x 64-bit:  %.2f ns\n", (now() - t) / n / 4 * 1e9);
    __m512d accd[4] = {0};
    t = now();
    for (long i = 0; i < n; i++)
        for (int k = 0; k < 4; k++)
            accd[k] = _mm512_add_pd(accd[k], _mm512_i32gather_pd(idx8[k], (double *)(data + (i & 7)), 4));
    printf("zmm gather, 8 x 64-bit:  %.2f ns\n", (now() - t) / n / 4 * 1e9);
    __m512 acc16[4] = {0};
    t = now();
    for (long i = 0; i < n; i++)
        for (int k = 0; k < 4; k++)
            acc16[k] = _mm512_add_ps(acc16[k], _mm512_i32gather_ps(idx16[k], data + (i & 7), 4));
    printf("zmm gather, 16 x 32-bit: %.2f ns\n", (now() - t) / n / 4 * 1e9);
    /* Keep the sums alive. */
    float s = 0, o[16];
    double d[8];
    for (int k = 0; k < 4; k++) {
        _mm256_storeu_ps(o, acc[k]);
        s += o[0];
        _mm256_storeu_pd(d, accq[k]);
        s += d[1];
        _mm512_storeu_pd(d, accd[k]);
        s += d[0];
        _mm512_storeu_ps(o, acc16[k]);
        s += o[3];
    }
    printf("(checksum %g)\n", s);
    return 0;
}
