/* policy_demo: loads a policy file twice (from its path and from its bytes), then reads
 * observations from stdin, one per line as hex IEEE-754 bit patterns, and prints each action
 * the same way. The actions come from one policy_act_batch call over all observations through
 * the first handle, and from one policy_act call per observation through the second: both
 * must give the same bits.
 *
 *   cc policy_demo.c $(pkg-config --cflags --libs policy-ffi) -o policy_demo
 *   ./policy_demo policy.fpol < observations.txt
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "policy_ffi.h"

#define CHECK(call)                                                                  \
    do {                                                                             \
        policy_status status_ = (call);                                              \
        if (status_ != POLICY_OK) {                                                  \
            fprintf(stderr, "%s: status %" PRIu32 " (%s)\n", #call, status_,         \
                    policy_status_message(status_));                                 \
            exit(1);                                                                 \
        }                                                                            \
    } while (0)

static unsigned char *read_file(const char *path, size_t *len) {
    FILE *file = fopen(path, "rb");
    if (file == NULL) {
        perror(path);
        exit(1);
    }
    size_t capacity = 4096, used = 0, got;
    unsigned char *bytes = malloc(capacity);
    while (bytes != NULL && (got = fread(bytes + used, 1, capacity - used, file)) > 0) {
        used += got;
        if (used == capacity) {
            capacity *= 2;
            unsigned char *grown = realloc(bytes, capacity);
            if (grown == NULL) {
                free(bytes);
            }
            bytes = grown;
        }
    }
    fclose(file);
    if (bytes == NULL) {
        fputs("out of memory\n", stderr);
        exit(1);
    }
    *len = used;
    return bytes;
}

static void print_names(const PolicyHandle *policy, size_t count, int actions) {
    for (size_t i = 0; i < count; i++) {
        char name[256];
        size_t len = 0;
        policy_status status = actions ? policy_action_name(policy, i, name, sizeof name, &len)
                                       : policy_observation_name(policy, i, name, sizeof name, &len);
        if (status == POLICY_ERR_NO_NAMES) {
            return;
        }
        CHECK(status);
        fprintf(stderr, "%s %zu: %s\n", actions ? "action" : "observation", i, name);
    }
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: %s <policy file> < observations\n", argv[0]);
        return 2;
    }
    if (policy_abi_version() != POLICY_ABI_VERSION) {
        fprintf(stderr, "library ABI %" PRIu32 ", header ABI %d\n", policy_abi_version(), POLICY_ABI_VERSION);
        return 1;
    }
    fprintf(stderr, "policy-ffi %s\n", policy_version());

    PolicyHandle *from_file = NULL, *from_bytes = NULL;
    CHECK(policy_load_file(argv[1], &from_file));
    size_t len = 0;
    unsigned char *bytes = read_file(argv[1], &len);
    CHECK(policy_load_bytes(bytes, len, &from_bytes));
    free(bytes); /* the handle keeps its own copy */

    size_t observation_size = 0, action_size = 0;
    CHECK(policy_observation_size(from_file, &observation_size));
    CHECK(policy_action_size(from_file, &action_size));
    print_names(from_file, observation_size, 0);
    print_names(from_file, action_size, 1);

    /* all observations, row after row (observation_size floats apart) */
    size_t rows = 0, capacity = 16;
    float *observations = malloc(capacity * observation_size * sizeof(float));
    for (;;) {
        if (observations == NULL) {
            fputs("out of memory\n", stderr);
            return 1;
        }
        size_t i = 0;
        for (; i < observation_size; i++) {
            uint32_t bits;
            if (scanf("%" SCNx32, &bits) != 1) {
                break;
            }
            memcpy(&observations[rows * observation_size + i], &bits, sizeof bits);
        }
        if (i == 0) {
            break;
        }
        if (i != observation_size) {
            fprintf(stderr, "incomplete observation line\n");
            return 1;
        }
        if (++rows == capacity) {
            capacity *= 2;
            float *grown = realloc(observations, capacity * observation_size * sizeof(float));
            if (grown == NULL) {
                free(observations);
            }
            observations = grown;
        }
    }
    float *actions = calloc(rows + 1, action_size * sizeof(float));
    float *again = calloc(action_size, sizeof(float));
    if (actions == NULL || again == NULL) {
        fputs("out of memory\n", stderr);
        return 1;
    }
    size_t failed_row = 0;
    CHECK(policy_act_batch(from_file, observations, rows, observation_size, actions, action_size, &failed_row));
    for (size_t row = 0; row < rows; row++) {
        float *action = &actions[row * action_size];
        CHECK(policy_act(from_bytes, &observations[row * observation_size], observation_size, again, action_size));
        if (memcmp(action, again, action_size * sizeof(float)) != 0) {
            fprintf(stderr, "the batch and the single call disagree on row %zu\n", row);
            return 1;
        }
        for (size_t a = 0; a < action_size; a++) {
            uint32_t bits;
            memcpy(&bits, &action[a], sizeof bits);
            printf(a + 1 < action_size ? "%08" PRIx32 " " : "%08" PRIx32 "\n", bits);
        }
    }
    free(observations);
    free(actions);
    free(again);
    CHECK(policy_free(from_file));
    CHECK(policy_free(from_bytes));
    return 0;
}
