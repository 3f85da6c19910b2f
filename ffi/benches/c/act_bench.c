/* act_bench: policy_act timed from C (linked statically), the way benches/act_table.rs times the
 * Rust side: per-call time of 2000 batches of 20 calls, min and median. Rows: the host's default
 * floating-point mode; a host running FTZ+DAZ (policy_act then switches MXCSR twice per call);
 * one read of the policy's bytes with AVX loads and adds, no multiplies (the memory floor); and
 * policy_observation_size, which is the ABI's own cost per call (lookup, guard, MXCSR read);
 * and policy_act_batch over 16 and 256 observations, per observation.
 * Usage: act_bench <policy file>; prints "name|min_us|median_us" lines. */
#define _POSIX_C_SOURCE 200112L
#include <immintrin.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "policy_ffi.h"

#define BATCHES 2000
#define CALLS 20

static double seconds(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int by_value(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void report(const char *name, double *times) {
    qsort(times, BATCHES, sizeof *times, by_value);
    printf("%s|%.3f|%.3f\n", name, times[0] * 1e6, times[BATCHES / 2] * 1e6);
}

/* The sum of the bytes as floats, 8 independent 8-lane sums: every 32-byte block read once. */
__attribute__((target("avx"))) static float read_once(const float *data, size_t n) {
    __m256 s0 = _mm256_setzero_ps(), s1 = s0, s2 = s0, s3 = s0, s4 = s0, s5 = s0, s6 = s0, s7 = s0;
    size_t i;
    float out[8];
    for (i = 0; i + 64 <= n; i += 64) {
        s0 = _mm256_add_ps(s0, _mm256_load_ps(data + i));
        s1 = _mm256_add_ps(s1, _mm256_load_ps(data + i + 8));
        s2 = _mm256_add_ps(s2, _mm256_load_ps(data + i + 16));
        s3 = _mm256_add_ps(s3, _mm256_load_ps(data + i + 24));
        s4 = _mm256_add_ps(s4, _mm256_load_ps(data + i + 32));
        s5 = _mm256_add_ps(s5, _mm256_load_ps(data + i + 40));
        s6 = _mm256_add_ps(s6, _mm256_load_ps(data + i + 48));
        s7 = _mm256_add_ps(s7, _mm256_load_ps(data + i + 56));
    }
    s0 = _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(s0, s1), _mm256_add_ps(s2, s3)),
                       _mm256_add_ps(_mm256_add_ps(s4, s5), _mm256_add_ps(s6, s7)));
    _mm256_storeu_ps(out, s0);
    return out[0];
}

int main(int argc, char **argv) {
    static double plain[BATCHES], ftz[BATCHES], floor_[BATCHES], lookup[BATCHES], batch16[BATCHES], batch256[BATCHES];
    static float observations[256 * 15], actions[256 * 3];
    float observation[15], action[3];
    volatile float sink = 0.0f;
    PolicyHandle *policy = NULL;
    unsigned int host = _mm_getcsr();
    size_t n_obs = 0, n_act = 0, len = 0, i;
    int b, c;
    float *bytes = aligned_alloc(64, 1 << 20);
    FILE *file = argc == 2 ? fopen(argv[1], "rb") : NULL;
    if (file == NULL || bytes == NULL || policy_load_file(argv[1], &policy) != POLICY_OK) {
        fprintf(stderr, "usage: %s <policy file>\n", argv[0]);
        return 2;
    }
    len = fread(bytes, 1, 1 << 20, file);
    fclose(file);
    policy_observation_size(policy, &n_obs);
    policy_action_size(policy, &n_act);
    if (n_obs != 15 || n_act != 3) {
        fprintf(stderr, "expected a 15-observation, 3-action policy\n");
        return 2;
    }
    for (i = 0; i < 15; i++) {
        observation[i] = 0.1f * (float)i - 0.7f;
    }
    for (i = 0; i < 256 * 15; i++) {
        observations[i] = observation[i % 15] + 0.001f * (float)(i / 15);
    }
    for (b = 0; b < BATCHES; b++) { /* interleaved, so that load bursts hit every row alike */
        double t = seconds();
        for (c = 0; c < CALLS; c++) {
            if (policy_act(policy, observation, 15, action, 3) != POLICY_OK) {
                return 1;
            }
        }
        plain[b] = (seconds() - t) / CALLS;
        _mm_setcsr(host | 0x8040);
        t = seconds();
        for (c = 0; c < CALLS; c++) {
            policy_act(policy, observation, 15, action, 3);
        }
        ftz[b] = (seconds() - t) / CALLS;
        _mm_setcsr(host);
        t = seconds();
        for (c = 0; c < CALLS; c++) {
            sink += read_once(bytes, len / 4);
        }
        floor_[b] = (seconds() - t) / CALLS;
        t = seconds();
        for (c = 0; c < CALLS; c++) {
            policy_observation_size(policy, &n_obs);
        }
        lookup[b] = (seconds() - t) / CALLS;
        t = seconds();
        for (c = 0; c < CALLS; c++) {
            policy_act_batch(policy, observations, 16, 15, actions, 3, NULL);
        }
        batch16[b] = (seconds() - t) / (CALLS * 16);
        t = seconds();
        if (policy_act_batch(policy, observations, 256, 15, actions, 3, NULL) != POLICY_OK) {
            return 1;
        }
        batch256[b] = (seconds() - t) / 256;
    }
    report("C: policy_act", plain);
    report("C: policy_act, host in FTZ+DAZ (MXCSR switched)", ftz);
    report("C: read the policy's bytes once (AVX adds)", floor_);
    report("C: policy_observation_size (handle lookup, guard, MXCSR read)", lookup);
    report("C: policy_act_batch, 16 observations (per observation)", batch16);
    report("C: policy_act_batch, 256 observations (per observation)", batch256);
    policy_free(policy);
    free(bytes);
    return sink == 12345.0f;
}
