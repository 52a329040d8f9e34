/* What eight float loads cost on an AVX2 CPU without AVX-512, three ways: one eight-lane
 * gather, four 64-bit gathers of neighbouring pairs (the trilinear x-neighbours), and eight
 * scalar loads assembled into a vector. Four independent chains from an L1-resident table,
 * so the figures are throughput; the three are timed in turn, rounds interleaved.
 *
 *   gcc -O2 -mavx2 -o /tmp/gathers_avx2 bench/micro/gathers_avx2.c && /tmp/gathers_avx2
 */
#include <immintrin.h>
#include <stdio.h>
#include <time.h>

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + t.tv_nsec * 1e-9;
}

static float data[8192] __attribute__((aligned(64)));
static const long N = 10000000;

static double gather8(__m256i idx[4], float *sink) {
    __m256 acc[4] = {0};
    double t = now();
    for (long i = 0; i < N; i++)
        for (int k = 0; k < 4; k++)
            acc[k] = _mm256_add_ps(acc[k], _mm256_i32gather_ps(data + (i & 7), idx[k], 4));
    t = (now() - t) / N / 4 * 1e9;
    for (int k = 0; k < 4; k++) sink[0] += acc[k][1];
    return t;
}

static double pairs4(__m256i idx[4], float *sink) {
    /* Eight floats as four (x, x+1) pairs: 4 x 64-bit elements. */
    __m256d acc[4] = {0};
    double t = now();
    for (long i = 0; i < N; i++)
        for (int k = 0; k < 4; k++)
            acc[k] = _mm256_add_pd(acc[k], _mm256_i32gather_pd((double *)(data + (i & 7)),
                                                               _mm256_castsi256_si128(idx[k]), 4));
    t = (now() - t) / N / 4 * 1e9;
    for (int k = 0; k < 4; k++) sink[0] += acc[k][1];
    return t;
}

static double scalar8(int a[4][8], float *sink) {
    __m256 acc[4] = {0};
    double t = now();
    for (long i = 0; i < N; i++)
        for (int k = 0; k < 4; k++) {
            const float *p = data + (i & 7);
            const int *x = a[k];
            __m256 v = _mm256_setr_ps(p[x[0]], p[x[1]], p[x[2]], p[x[3]], p[x[4]], p[x[5]],
                                      p[x[6]], p[x[7]]);
            acc[k] = _mm256_add_ps(acc[k], v);
        }
    t = (now() - t) / N / 4 * 1e9;
    for (int k = 0; k < 4; k++) sink[0] += acc[k][2];
    return t;
}

int main(void) {
    for (int i = 0; i < 8192; i++) data[i] = i * 0.5f;
    int a[4][8];
    __m256i idx[4];
    for (int k = 0; k < 4; k++) {
        for (int j = 0; j < 8; j++) a[k][j] = (j * 37 + k * 101) % 4000;
        idx[k] = _mm256_loadu_si256((void *)a[k]);
    }
    float sink = 0;
    for (int round = 0; round < 3; round++) {
        double g = gather8(idx, &sink), p = pairs4(idx, &sink), s = scalar8(a, &sink);
        printf("round %d: ymm gather 8 x 32-bit %.2f ns, 4 x 64-bit pairs %.2f ns, "
               "8 scalar loads + assembly %.2f ns\n", round, g, p, s);
    }
    printf("(checksum %g)\n", sink);
    return 0;
}
