/* misuse: a hostile C host against policy_ffi.h. Every documented misuse returns its status code
 * (run by tests/c_examples.rs three ways: plain glibc malloc, ASan + UBSan, valgrind).
 *
 * Usage: misuse <golden policy file (7 observations, 3 actions, names)> <mode>
 *   mode "plain":    also requires that freed library memory really is reused by the next load
 *                    (glibc's allocator, watched through -Wl,--wrap=malloc,...), and runs the
 *                    out-of-memory checks under RLIMIT_AS
 *   mode "asan":     AddressSanitizer's allocator (quarantine: no reuse), no RLIMIT_AS
 *   mode "valgrind": as "asan"; valgrind does not emulate FTZ/DAZ, so those checks are skipped
 * Exit status 0 iff every check passes; failures are printed on stderr, nothing else is. */
#define _GNU_SOURCE
#include <float.h>
#include <inttypes.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>
#if defined(__x86_64__)
#include <xmmintrin.h>
#endif

#include "policy_ffi.h"

static int failures = 0;

#define EXPECT(call, expected)                                                                 \
    do {                                                                                       \
        policy_status got_ = (call);                                                           \
        if (got_ != (policy_status)(expected)) {                                               \
            fprintf(stderr, "FAIL line %d: %s: got %" PRIu32 " (%s), expected %s\n", __LINE__, \
                    #call, got_, policy_status_message(got_), #expected);                      \
            failures++;                                                                        \
        }                                                                                      \
    } while (0)

#define CHECK(condition)                                                                       \
    do {                                                                                       \
        if (!(condition)) {                                                                    \
            fprintf(stderr, "FAIL line %d: %s\n", __LINE__, #condition);                       \
            failures++;                                                                        \
        }                                                                                      \
    } while (0)

/* A handle value that no load returns: a failed load must overwrite it with NULL. */
#define SENTINEL ((PolicyHandle *)(uintptr_t)0x5e9)

/* ---- the library's heap traffic, seen through -Wl,--wrap (item 1: is freed memory reused?) ---- */

void *__real_malloc(size_t size);
void *__real_calloc(size_t count, size_t size);
void *__real_realloc(void *old, size_t size);
void __real_free(void *block);

enum { WATCH_NONE, WATCH_ALLOCATIONS, WATCH_FREES };
#define WATCHED 1024
static int watching = WATCH_NONE;
static void *watched[WATCHED];
static size_t n_watched = 0;

static void watch(int what, void *block) {
    if (watching == what && block != NULL && n_watched < WATCHED) {
        watched[n_watched++] = block;
    }
}

void *__wrap_malloc(size_t size) {
    void *block = __real_malloc(size);
    watch(WATCH_ALLOCATIONS, block);
    return block;
}

void *__wrap_calloc(size_t count, size_t size) {
    void *block = __real_calloc(count, size);
    watch(WATCH_ALLOCATIONS, block);
    return block;
}

void *__wrap_realloc(void *old, size_t size) {
    void *block;
    watch(WATCH_FREES, old);
    block = __real_realloc(old, size);
    watch(WATCH_ALLOCATIONS, block);
    return block;
}

void __wrap_free(void *block) {
    watch(WATCH_FREES, block);
    __real_free(block);
}

/* ---- policy files built here: CRC-32 (zlib's) and the format's sections ---- */

static uint32_t crc32_of(const uint8_t *bytes, size_t len) {
    static uint32_t table[256];
    uint32_t crc = 0xffffffffu;
    size_t i;
    if (table[1] == 0) {
        uint32_t n, k, c;
        for (n = 0; n < 256; n++) {
            for (c = n, k = 0; k < 8; k++) {
                c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
            }
            table[n] = c;
        }
    }
    for (i = 0; i < len; i++) {
        crc = table[(crc ^ bytes[i]) & 0xff] ^ (crc >> 8);
    }
    return crc ^ 0xffffffffu;
}

static void put_u32(uint8_t *at, uint32_t value) {
    at[0] = (uint8_t)value;
    at[1] = (uint8_t)(value >> 8);
    at[2] = (uint8_t)(value >> 16);
    at[3] = (uint8_t)(value >> 24);
}

static void put_f32(uint8_t *at, float value) {
    uint32_t bits;
    memcpy(&bits, &value, 4);
    put_u32(at, bits);
}

/* Rewrites the trailing checksum after an edit, so that the check behind it is reached. */
static void reseal(uint8_t *bytes, size_t len) {
    put_u32(bytes + len - 4, crc32_of(bytes, len - 4));
}

/* A policy without names or normalisation: `layers` layers of widths[0..layers], every weight
 * `weight`, every bias 0, activation `activation`, actions in [-1, 1]. Caller frees; *len set. */
static uint8_t *build_policy(uint32_t layers, const uint32_t *widths, uint32_t activation,
                             float weight, size_t *len) {
    size_t size = 12 + 4 * (layers + 1) + 4 * layers + 8 * widths[layers] + 4, at, i;
    uint32_t l;
    uint8_t *bytes;
    for (l = 0; l < layers; l++) {
        size += 4 * ((size_t)widths[l] * widths[l + 1] + widths[l + 1]);
    }
    bytes = malloc(size);
    if (bytes == NULL) {
        return NULL;
    }
    memcpy(bytes, "FPOL\1\0\0\0", 8);
    put_u32(bytes + 8, layers);
    at = 12;
    for (l = 0; l <= layers; l++, at += 4) {
        put_u32(bytes + at, widths[l]);
    }
    for (l = 0; l < layers; l++, at += 4) {
        put_u32(bytes + at, activation);
    }
    for (i = 0; i < widths[layers]; i++, at += 4) {
        put_f32(bytes + at, -1.0f);
    }
    for (i = 0; i < widths[layers]; i++, at += 4) {
        put_f32(bytes + at, 1.0f);
    }
    for (l = 0; l < layers; l++) {
        for (i = 0; i < (size_t)widths[l] * widths[l + 1]; i++, at += 4) {
            put_f32(bytes + at, weight);
        }
        for (i = 0; i < widths[l + 1]; i++, at += 4) {
            put_f32(bytes + at, 0.0f);
        }
    }
    reseal(bytes, size);
    *len = size;
    return bytes;
}

static uint8_t *read_file(const char *path, size_t *len) {
    FILE *file = fopen(path, "rb");
    uint8_t *bytes = malloc(1 << 20);
    *len = 0;
    if (file == NULL || bytes == NULL) {
        fprintf(stderr, "cannot read %s\n", path);
        exit(2);
    }
    *len = fread(bytes, 1, 1 << 20, file);
    fclose(file);
    return bytes;
}

static uint32_t bits_of(float value) {
    uint32_t bits;
    memcpy(&bits, &value, 4);
    return bits;
}

/* The golden policy's action for `observation`, as bits (3 actions). */
static policy_status act_bits(PolicyHandle *policy, const float *observation, uint32_t bits[3]) {
    float action[3];
    policy_status status = policy_act(policy, observation, 7, action, 3);
    int i;
    for (i = 0; i < 3; i++) {
        bits[i] = bits_of(action[i]);
    }
    return status;
}

/* ---- the checks, by the item numbers ---- */

/* 1: a freed handle stays invalid after its memory is reused by the next load. */
static void freed_handle_whose_memory_is_reused(const char *path, int require_reuse) {
    PolicyHandle *a = NULL, *b = NULL;
    float observation[7] = {0.5f, -0.25f, 0.0f, 1.0f, 2.0f, -3.0f, 0.125f}, action[3];
    size_t size = 0, freed_of_a, i, j, reused = 0;
    EXPECT(policy_load_file(path, &a), POLICY_OK);
    n_watched = 0;
    watching = WATCH_FREES;
    EXPECT(policy_free(a), POLICY_OK);
    freed_of_a = n_watched;
    watching = WATCH_ALLOCATIONS;
    EXPECT(policy_load_file(path, &b), POLICY_OK);
    watching = WATCH_NONE;
    for (i = freed_of_a; i < n_watched; i++) {
        for (j = 0; j < freed_of_a; j++) {
            reused += watched[i] == watched[j];
        }
    }
    printf("blocks freed with A and reused by B: %zu of %zu\n", reused, freed_of_a);
    if (require_reuse) {
        CHECK(freed_of_a > 0 && reused > 0);
    }
    CHECK(a != b);
    EXPECT(policy_act(a, observation, 7, action, 3), POLICY_ERR_INVALID_HANDLE);
    EXPECT(policy_observation_size(a, &size), POLICY_ERR_INVALID_HANDLE);
    EXPECT(policy_action_name(a, 0, NULL, 0, &size), POLICY_ERR_INVALID_HANDLE);
    EXPECT(policy_free(a), POLICY_ERR_INVALID_HANDLE);
    EXPECT(policy_act(b, observation, 7, action, 3), POLICY_OK);
    EXPECT(policy_free(b), POLICY_OK);
    EXPECT(policy_free(b), POLICY_ERR_INVALID_HANDLE);
    EXPECT(policy_free(a), POLICY_ERR_INVALID_HANDLE);
}

/* Sparse ids: with three policies loaded, every live handle +- 1 and +- 8 bytes and `randoms`
 * random words are refused, and the three still act as before (nothing was freed or changed). */
static void corrupted_handles(const char *path, long randoms) {
    PolicyHandle *live[3] = {NULL, NULL, NULL};
    float observation[7] = {0.5f, -0.25f, 0.0f, 1.0f, 2.0f, -3.0f, 0.125f}, before[3][3], after[3];
    const ptrdiff_t offsets[4] = {-8, -1, 1, 8};
    uint64_t state = 0x9e3779b97f4a7c15u;
    size_t size = 0;
    long refused = 0, r;
    int i, j, o;
    for (i = 0; i < 3; i++) {
        EXPECT(policy_load_file(path, &live[i]), POLICY_OK);
        EXPECT(policy_act(live[i], observation, 7, before[i], 3), POLICY_OK);
    }
    for (i = 0; i < 3; i++) {
        for (o = 0; o < 4; o++) {
            PolicyHandle *near = (PolicyHandle *)((uintptr_t)live[i] + (uintptr_t)offsets[o]);
            EXPECT(policy_observation_size(near, &size), POLICY_ERR_INVALID_HANDLE);
            EXPECT(policy_act(near, observation, 7, after, 3), POLICY_ERR_INVALID_HANDLE);
            EXPECT(policy_free(near), POLICY_ERR_INVALID_HANDLE);
        }
    }
    for (r = 0; r < randoms; r++) {
        PolicyHandle *word;
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        word = (PolicyHandle *)(uintptr_t)state;
        if (word == NULL || word == live[0] || word == live[1] || word == live[2]) {
            continue;
        }
        refused += policy_free(word) == POLICY_ERR_INVALID_HANDLE;
    }
    printf("random words refused by policy_free: %ld of %ld\n", refused, randoms);
    CHECK(refused == randoms);
    for (i = 0; i < 3; i++) {
        EXPECT(policy_act(live[i], observation, 7, after, 3), POLICY_OK);
        for (j = 0; j < 3; j++) {
            CHECK(bits_of(after[j]) == bits_of(before[i][j]));
        }
        EXPECT(policy_free(live[i]), POLICY_OK);
    }
}

/* The batch entry point: its refusals, and a NaN row reported by its index. */
static void batch_arguments(PolicyHandle *policy) {
    float observations[4 * 9] = {0}, actions[4 * 4] = {0}, single[3];
    size_t failed = 99, i;
    for (i = 0; i < 4 * 9; i++) {
        observations[i] = (float)i * 0.01f;
    }
    EXPECT(policy_act_batch(NULL, observations, 4, 9, actions, 4, &failed), POLICY_ERR_NULL_HANDLE);
    EXPECT(policy_act_batch(policy, NULL, 4, 9, actions, 4, &failed), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_act_batch(policy, observations, 4, 9, NULL, 4, &failed), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_act_batch(policy, observations, 4, 6, actions, 4, &failed), POLICY_ERR_OBSERVATION_LENGTH);
    CHECK(failed == 0);
    EXPECT(policy_act_batch(policy, observations, 4, 9, actions, 2, NULL), POLICY_ERR_ACTION_LENGTH);
    EXPECT(policy_act_batch(policy, observations, SIZE_MAX, 9, actions, 4, &failed), POLICY_ERR_OBSERVATION_LENGTH);
    EXPECT(policy_act_batch(policy, observations, 0, 9, actions, 4, &failed), POLICY_OK);
    EXPECT(policy_act_batch(policy, observations, 4, 9, actions, 4, NULL), POLICY_OK);
    for (i = 0; i < 4; i++) {
        int a;
        EXPECT(policy_act(policy, &observations[i * 9], 7, single, 3), POLICY_OK);
        for (a = 0; a < 3; a++) {
            CHECK(bits_of(single[a]) == bits_of(actions[i * 4 + a]));
        }
    }
    observations[2 * 9 + 3] = NAN;
    EXPECT(policy_act_batch(policy, observations, 4, 9, actions, 4, &failed), POLICY_ERR_NON_FINITE_OBSERVATION);
    CHECK(failed == 2);
}

/* 2: a huge, readable, legal buffer is judged without copying it. */
static void huge_buffers(const uint8_t *golden, size_t golden_len) {
    PolicyHandle *out = SENTINEL;
    size_t sizes[3] = {(size_t)1 << 40, (size_t)1 << 36, (size_t)1 << 32}, i;
    uint8_t *map = MAP_FAILED;
    for (i = 0; i < 3 && map == MAP_FAILED; i++) {
        map = mmap(NULL, sizes[i], PROT_READ | PROT_WRITE,
                   MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
    }
    CHECK(map != MAP_FAILED);
    if (map == MAP_FAILED) {
        return;
    }
    i--;
    EXPECT(policy_load_bytes(map, sizes[i], &out), POLICY_ERR_BAD_MAGIC); /* all zero */
    CHECK(out == NULL);
    memcpy(map, golden, golden_len);
    out = SENTINEL;
    EXPECT(policy_load_bytes(map, sizes[i], &out), POLICY_ERR_TRAILING_BYTES);
    CHECK(out == NULL);
    EXPECT(policy_load_bytes(map, golden_len, &out), POLICY_OK);
    EXPECT(policy_free(out), POLICY_OK);
    munmap(map, sizes[i]);
    /* A length no memory can have: still only the policy's own bytes are read. */
    out = SENTINEL;
    EXPECT(policy_load_bytes(golden, SIZE_MAX, &out), POLICY_ERR_TRAILING_BYTES);
    CHECK(out == NULL);
}

/* 2: an allocation that fails is a status code, not an abort (plain mode: RLIMIT_AS). */
static void out_of_memory(const char *scratch_file) {
    uint32_t widths[9] = {1024, 1024, 1024, 1024, 1024, 1024, 1024, 1024, 1024};
    size_t len = 0;
    uint8_t *big = build_policy(8, widths, 1, 0.0f, &len); /* 33.6 MB, legal */
    PolicyHandle *out = SENTINEL;
    struct rlimit saved, limited;
    FILE *file = fopen(scratch_file, "wb");
    long pages = 0, page = sysconf(_SC_PAGESIZE);
    FILE *statm = fopen("/proc/self/statm", "r");
    CHECK(big != NULL && file != NULL && statm != NULL && fscanf(statm, "%ld", &pages) == 1);
    if (big == NULL || file == NULL || statm == NULL) {
        return;
    }
    fclose(statm);
    CHECK(fwrite(big, 1, len, file) == len);
    fclose(file);
    getrlimit(RLIMIT_AS, &saved);
    limited = saved;
    limited.rlim_cur = (rlim_t)pages * (rlim_t)page + (16u << 20); /* 16 MiB of room */
    CHECK(setrlimit(RLIMIT_AS, &limited) == 0);
    EXPECT(policy_load_bytes(big, len, &out), POLICY_ERR_OUT_OF_MEMORY);
    CHECK(out == NULL);
    out = SENTINEL;
    EXPECT(policy_load_file(scratch_file, &out), POLICY_ERR_OUT_OF_MEMORY);
    CHECK(out == NULL);
    setrlimit(RLIMIT_AS, &saved);
    EXPECT(policy_load_bytes(big, len, &out), POLICY_OK); /* and it loads with room */
    EXPECT(policy_free(out), POLICY_OK);
    remove(scratch_file);
    free(big);
}

/* 3: *out is NULL after every failure, NULL inputs included. */
static void out_is_null_after_every_failure(const char *path) {
    PolicyHandle *out = SENTINEL;
    EXPECT(policy_load_bytes(NULL, 10, &out), POLICY_ERR_NULL_ARGUMENT);
    CHECK(out == NULL);
    out = SENTINEL;
    EXPECT(policy_load_file(NULL, &out), POLICY_ERR_NULL_ARGUMENT);
    CHECK(out == NULL);
    out = SENTINEL;
    EXPECT(policy_load_file("/nonexistent/policy.fpol", &out), POLICY_ERR_IO);
    CHECK(out == NULL);
    out = SENTINEL;
    EXPECT(policy_load_bytes((const uint8_t *)"hello, world", 12, &out), POLICY_ERR_BAD_MAGIC);
    CHECK(out == NULL);
    out = SENTINEL;
    EXPECT(policy_load_bytes((const uint8_t *)"FPOL", 4, &out), POLICY_ERR_TRUNCATED);
    CHECK(out == NULL);
    out = SENTINEL;
    EXPECT(policy_load_bytes((const uint8_t *)"", 0, &out), POLICY_ERR_TRUNCATED);
    CHECK(out == NULL);
    EXPECT(policy_load_file(path, NULL), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_load_bytes((const uint8_t *)"", 0, NULL), POLICY_ERR_NULL_ARGUMENT);
}

/* 5: endless files: reads stop at the header's bound. */
struct endless {
    int fd;
    const uint8_t *head;
    size_t head_len;
};

static void *write_forever(void *arg) {
    const struct endless *pipe_end = arg;
    static const uint8_t zeros[4096];
    if (write(pipe_end->fd, pipe_end->head, pipe_end->head_len) == (ssize_t)pipe_end->head_len) {
        while (write(pipe_end->fd, zeros, sizeof zeros) > 0) {
        }
    }
    close(pipe_end->fd);
    return NULL;
}

static void endless_files(const uint8_t *golden, size_t golden_len) {
    PolicyHandle *out = SENTINEL;
    int fds[2];
    char path[64];
    pthread_t writer;
    struct endless pipe_end;
    EXPECT(policy_load_file("/dev/zero", &out), POLICY_ERR_BAD_MAGIC);
    CHECK(out == NULL);
    /* A valid policy followed by zeros without end, through a pipe. */
    signal(SIGPIPE, SIG_IGN);
    CHECK(pipe(fds) == 0);
    pipe_end.fd = fds[1];
    pipe_end.head = golden;
    pipe_end.head_len = golden_len;
    CHECK(pthread_create(&writer, NULL, write_forever, &pipe_end) == 0);
    snprintf(path, sizeof path, "/dev/fd/%d", fds[0]);
    out = SENTINEL;
    EXPECT(policy_load_file(path, &out), POLICY_ERR_TRAILING_BYTES);
    CHECK(out == NULL);
    close(fds[0]); /* the writer now fails with EPIPE and stops */
    pthread_join(writer, NULL);
}

/* 6: overflow anywhere inside the network is an error, never a plausible action. */
static void overflow_inside_the_network(PolicyHandle *golden) {
    static const uint32_t widths[3] = {7, 4, 3};
    float observation[7], action[3];
    size_t len = 0;
    uint8_t *bytes = build_policy(2, widths, 1, 0.5f, &len); /* ReLU, ReLU, no normalisation */
    PolicyHandle *relu = NULL;
    int i;
    for (i = 0; i < 7; i++) {
        observation[i] = FLT_MAX;
    }
    /* The golden actor normalises: (FLT_MAX - mean) / std overflows there already. */
    EXPECT(policy_act(golden, observation, 7, action, 3), POLICY_ERR_OVERFLOW);
    /* The first layer's sum overflows to inf; ReLU and the clamp would have made it `high`. */
    CHECK(bytes != NULL);
    if (bytes != NULL) {
        EXPECT(policy_load_bytes(bytes, len, &relu), POLICY_OK);
        EXPECT(policy_act(relu, observation, 7, action, 3), POLICY_ERR_OVERFLOW);
        for (i = 0; i < 7; i++) {
            observation[i] = 1.0e37f; /* 7 x 0.5e37: finite; the second layer: finite */
        }
        EXPECT(policy_act(relu, observation, 7, action, 3), POLICY_OK);
        EXPECT(policy_free(relu), POLICY_OK);
        free(bytes);
    }
    for (i = 0; i < 7; i++) {
        observation[i] = 1.0e3f;
    }
    EXPECT(policy_act(golden, observation, 7, action, 3), POLICY_OK);
}

/* 7: a name with a NUL byte is refused. */
static void name_with_nul(const uint8_t *golden, size_t golden_len) {
    uint8_t *bytes = malloc(golden_len);
    uint8_t *name;
    PolicyHandle *out = SENTINEL;
    CHECK(bytes != NULL);
    if (bytes == NULL) {
        return;
    }
    memcpy(bytes, golden, golden_len);
    name = memmem(bytes, golden_len, "obs_3", 5);
    CHECK(name != NULL);
    if (name != NULL) {
        name[3] = '\0'; /* "obs\0" + "3": C would see "obs" */
        EXPECT(policy_load_bytes(bytes, golden_len, &out), POLICY_ERR_CHECKSUM_MISMATCH);
        reseal(bytes, golden_len);
        EXPECT(policy_load_bytes(bytes, golden_len, &out), POLICY_ERR_BAD_NAME);
        CHECK(out == NULL);
    }
    free(bytes);
}

/* 7: the host's floating-point mode does not change the bits (x86-64: MXCSR). */
#if defined(__x86_64__)
static void floating_point_mode(PolicyHandle *golden, int emulated) {
    static const uint32_t widths[2] = {2, 1};
    float tiny[2] = {1.0e-39f, 3.0e-39f}, action[1], observation[7] = {0.1f, -0.2f, 0.3f, 0.7f,
                                                                        -1.1f, 2.3f, 0.05f};
    volatile float subnormal = 1.0e-39f, flushed;
    size_t len = 0;
    uint8_t *bytes = build_policy(1, widths, 0, 0.5f, &len); /* a = 0.5 (x0 + x1): subnormal */
    PolicyHandle *identity = NULL;
    uint32_t expected, expected_golden[3], got_golden[3];
    unsigned int host = _mm_getcsr();
    CHECK(bytes != NULL);
    if (bytes == NULL) {
        return;
    }
    EXPECT(policy_load_bytes(bytes, len, &identity), POLICY_OK);
    free(bytes);
    EXPECT(policy_act(identity, tiny, 2, action, 1), POLICY_OK);
    expected = bits_of(action[0]);
    CHECK(expected != 0 && fabsf(action[0]) < FLT_MIN); /* a subnormal result */
    EXPECT(act_bits(golden, observation, expected_golden), POLICY_OK);

    _mm_setcsr(host | 0x8040); /* FTZ (bit 15) | DAZ (bit 6) */
    flushed = subnormal * 1.0f;
    if (flushed != 0.0f && emulated) {
        printf("FTZ/DAZ not emulated here: skipped\n");
    } else {
        CHECK(flushed == 0.0f); /* the mode really is on for C code */
        EXPECT(policy_act(identity, tiny, 2, action, 1), POLICY_OK);
        CHECK(bits_of(action[0]) == expected);
        CHECK(_mm_getcsr() == (host | 0x8040)); /* and the host's mode is back */
    }
    _mm_setcsr((host & ~0x6000u) | _MM_ROUND_TOWARD_ZERO);
    EXPECT(act_bits(golden, observation, got_golden), POLICY_OK);
    CHECK(memcmp(got_golden, expected_golden, sizeof got_golden) == 0);
    _mm_setcsr(host & ~(unsigned int)_MM_MASK_OVERFLOW); /* an unmasked overflow would trap */
    for (len = 0; len < 7; len++) {
        observation[len] = FLT_MAX;
    }
    EXPECT(act_bits(golden, observation, got_golden), POLICY_ERR_OVERFLOW);
    _mm_setcsr(host);
    EXPECT(policy_free(identity), POLICY_OK);
}
#endif

/* ---- a thread with a small stack: the ffi README's figures (policy_act 16 KiB, a batch 48 KiB
 * for the Hopper policy; 28 and 76 KiB with 1024-wide layers, on Zen 5) with room to spare ---- */

struct stack_call {
    PolicyHandle *policy;
    size_t observation_size;
    int batch;
    policy_status status;
};

static void *call_on_this_stack(void *arg) {
    struct stack_call *call = arg;
    static float observations[256 * 7], actions[256 * 3];
    size_t i, failed = 0;
    for (i = 0; i < 256 * 7; i++) {
        observations[i] = 0.5f - 0.01f * (float)(i % 13);
    }
    call->status = call->batch ? policy_act_batch(call->policy, observations, 256, 7, actions, 3,
                                                  &failed)
                               : policy_act(call->policy, observations, 7, actions, 3);
    return NULL;
}

/* policy_act (batch 0) or a policy_act_batch of 256 (batch 1) on a thread of `kib` KiB. */
static policy_status on_a_stack_of(PolicyHandle *policy, size_t kib, int batch) {
    struct stack_call call = {0};
    pthread_attr_t attributes;
    pthread_t thread;
    call.policy = policy;
    call.batch = batch;
    call.status = POLICY_ERR_PANIC;
    CHECK(pthread_attr_init(&attributes) == 0);
    CHECK(pthread_attr_setstacksize(&attributes, kib * 1024) == 0);
    CHECK(pthread_create(&thread, &attributes, call_on_this_stack, &call) == 0);
    CHECK(pthread_join(thread, NULL) == 0);
    pthread_attr_destroy(&attributes);
    return call.status;
}

static void small_stacks(PolicyHandle *golden) {
    const uint32_t widths[] = {7, 1024, 1024, 3};
    size_t len = 0;
    uint8_t *bytes = build_policy(3, widths, 1, 0.01f, &len); /* ReLU, 1024 wide: legal, widest */
    PolicyHandle *wide = NULL;
    CHECK(bytes != NULL);
    EXPECT(policy_load_bytes(bytes, len, &wide), POLICY_OK);
    EXPECT(on_a_stack_of(golden, 64, 0), POLICY_OK);
    EXPECT(on_a_stack_of(golden, 128, 1), POLICY_OK);
    EXPECT(on_a_stack_of(wide, 64, 0), POLICY_OK);
    EXPECT(on_a_stack_of(wide, 128, 1), POLICY_OK);
    EXPECT(policy_free(wide), POLICY_OK);
    free(bytes);
}

/* The original checks: NULL and bogus handles, NULL buffers, lengths, non-finite input, names. */
static void arguments(PolicyHandle *policy) {
    float observation[64] = {0}, action[64] = {0};
    char name[64];
    size_t size = 0, len = 0;
    PolicyHandle *bogus = (PolicyHandle *)(void *)observation;
    EXPECT(policy_act(NULL, observation, 7, action, 3), POLICY_ERR_NULL_HANDLE);
    EXPECT(policy_act(bogus, observation, 7, action, 3), POLICY_ERR_INVALID_HANDLE);
    EXPECT(policy_act(SENTINEL, observation, 7, action, 3), POLICY_ERR_INVALID_HANDLE);
    EXPECT(policy_observation_size(NULL, &size), POLICY_ERR_NULL_HANDLE);
    EXPECT(policy_action_size(bogus, &size), POLICY_ERR_INVALID_HANDLE);
    EXPECT(policy_free(bogus), POLICY_ERR_INVALID_HANDLE);
    EXPECT(policy_free(NULL), POLICY_ERR_NULL_HANDLE);

    EXPECT(policy_observation_size(policy, NULL), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_action_size(policy, NULL), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_observation_size(policy, &size), POLICY_OK);
    CHECK(size == 7);
    EXPECT(policy_act(policy, NULL, size, action, 3), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_act(policy, observation, size, NULL, 3), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_act(policy, observation, size - 1, action, 3), POLICY_ERR_OBSERVATION_LENGTH);
    EXPECT(policy_act(policy, observation, SIZE_MAX, action, 3), POLICY_ERR_OBSERVATION_LENGTH);
    EXPECT(policy_act(policy, observation, size, action, 2), POLICY_ERR_ACTION_LENGTH);
    observation[2] = NAN;
    EXPECT(policy_act(policy, observation, size, action, 3), POLICY_ERR_NON_FINITE_OBSERVATION);
    observation[2] = INFINITY;
    EXPECT(policy_act(policy, observation, size, action, 3), POLICY_ERR_NON_FINITE_OBSERVATION);
    observation[2] = 0.0f;
    EXPECT(policy_act(policy, observation, size, action, 3), POLICY_OK);

    EXPECT(policy_action_name(policy, 0, name, sizeof name, NULL), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_action_name(policy, 0, NULL, 8, &len), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_action_name(policy, 0, NULL, 0, &len), POLICY_ERR_BUFFER_TOO_SMALL);
    CHECK(len == strlen("torque"));
    EXPECT(policy_action_name(policy, 0, name, 6, &len), POLICY_ERR_BUFFER_TOO_SMALL);
    EXPECT(policy_action_name(policy, 0, name, 7, &len), POLICY_OK);
    CHECK(strcmp(name, "torque") == 0);
    EXPECT(policy_action_name(policy, 3, name, sizeof name, &len), POLICY_ERR_INDEX_OUT_OF_RANGE);
    EXPECT(policy_observation_name(policy, size, name, sizeof name, &len),
           POLICY_ERR_INDEX_OUT_OF_RANGE);
    EXPECT(policy_observation_name(policy, 6, name, sizeof name, &len), POLICY_OK);
    CHECK(strcmp(name, "obs_6") == 0);

    CHECK(strcmp(policy_status_message(9999), "unknown status code") == 0);
    CHECK(strcmp(policy_status_message(POLICY_OK), "ok") == 0);
    CHECK(policy_abi_version() == POLICY_ABI_VERSION);
}

int main(int argc, char **argv) {
    PolicyHandle *policy = NULL;
    size_t golden_len = 0;
    uint8_t *golden;
    int plain, valgrind;
    char scratch[4096];
    if (argc != 3) {
        fprintf(stderr, "usage: %s <golden policy file> plain|asan|valgrind\n", argv[0]);
        return 2;
    }
    plain = strcmp(argv[2], "plain") == 0;
    valgrind = strcmp(argv[2], "valgrind") == 0;
    golden = read_file(argv[1], &golden_len);
    snprintf(scratch, sizeof scratch, "%s.big.fpol", argv[0]);

    freed_handle_whose_memory_is_reused(argv[1], plain);
    corrupted_handles(argv[1], plain ? 1000000 : 10000);
    huge_buffers(golden, golden_len);
    if (plain) {
        out_of_memory(scratch);
    }
    out_is_null_after_every_failure(argv[1]);
    endless_files(golden, golden_len);
    name_with_nul(golden, golden_len);

    EXPECT(policy_load_file(argv[1], &policy), POLICY_OK);
    overflow_inside_the_network(policy);
#if defined(__x86_64__)
    floating_point_mode(policy, valgrind);
#endif
    arguments(policy);
    batch_arguments(policy);
    small_stacks(policy);
    EXPECT(policy_free(policy), POLICY_OK);
    EXPECT(policy_free(policy), POLICY_ERR_INVALID_HANDLE);
    free(golden);

    if (failures == 0) {
        puts("all misuse checks passed");
    }
    return failures == 0 ? 0 : 1;
}
