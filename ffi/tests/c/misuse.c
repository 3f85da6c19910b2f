/* misuse: every documented misuse of the C ABI returns its error code (run under valgrind by
 * tests/c_examples.rs). Usage: misuse <policy file with names>. Exit status 0 iff all pass. */
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "policy_ffi.h"

static int failures = 0;

#define EXPECT(call, expected)                                                                 \
    do {                                                                                       \
        uint32_t got_ = (call);                                                                \
        if (got_ != (expected)) {                                                              \
            fprintf(stderr, "FAIL %s: got %" PRIu32 " (%s), expected %s\n", #call, got_,       \
                    policy_status_message(got_), #expected);                                   \
            failures++;                                                                        \
        }                                                                                      \
    } while (0)

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: %s <policy file>\n", argv[0]);
        return 2;
    }
    PolicyHandle *policy = NULL;
    float observation[64] = {0}, action[64] = {0};
    char name[64];
    size_t size = 0, len = 0;

    /* loading */
    EXPECT(policy_load_file(NULL, &policy), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_load_file(argv[1], NULL), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_load_file("/nonexistent/policy.fpol", &policy), POLICY_ERR_IO);
    if (policy != NULL) {
        fprintf(stderr, "FAIL: a failed load left a handle\n");
        failures++;
    }
    EXPECT(policy_load_bytes(NULL, 10, &policy), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_load_bytes((const uint8_t *)"hello, world", 12, &policy), POLICY_ERR_BAD_MAGIC);
    EXPECT(policy_load_bytes((const uint8_t *)"FPOL", 4, &policy), POLICY_ERR_TRUNCATED);
    EXPECT(policy_load_bytes((const uint8_t *)"", 0, &policy), POLICY_ERR_TRUNCATED);
    EXPECT(policy_load_file(argv[1], &policy), POLICY_OK);

    /* NULL handle, handles that were never created */
    PolicyHandle *bogus = (PolicyHandle *)(void *)observation;
    EXPECT(policy_act(NULL, observation, 7, action, 3), POLICY_ERR_NULL_HANDLE);
    EXPECT(policy_act(bogus, observation, 7, action, 3), POLICY_ERR_INVALID_HANDLE);
    EXPECT(policy_observation_size(NULL, &size), POLICY_ERR_NULL_HANDLE);
    EXPECT(policy_action_size(bogus, &size), POLICY_ERR_INVALID_HANDLE);
    EXPECT(policy_free(bogus), POLICY_ERR_INVALID_HANDLE);

    /* NULL buffers, wrong lengths, non-finite input */
    EXPECT(policy_observation_size(policy, NULL), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_action_size(policy, NULL), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_observation_size(policy, &size), POLICY_OK);
    EXPECT(policy_act(policy, NULL, size, action, 3), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_act(policy, observation, size, NULL, 3), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_act(policy, observation, size - 1, action, 3), POLICY_ERR_OBSERVATION_LENGTH);
    EXPECT(policy_act(policy, observation, 1000000, action, 3), POLICY_ERR_OBSERVATION_LENGTH);
    EXPECT(policy_act(policy, observation, size, action, 2), POLICY_ERR_ACTION_LENGTH);
    observation[2] = NAN;
    EXPECT(policy_act(policy, observation, size, action, 3), POLICY_ERR_NON_FINITE_OBSERVATION);
    observation[2] = INFINITY;
    EXPECT(policy_act(policy, observation, size, action, 3), POLICY_ERR_NON_FINITE_OBSERVATION);
    observation[2] = 0.0f;
    EXPECT(policy_act(policy, observation, size, action, 3), POLICY_OK);

    /* names */
    EXPECT(policy_action_name(policy, 0, name, sizeof name, NULL), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_action_name(policy, 0, NULL, 8, &len), POLICY_ERR_NULL_ARGUMENT);
    EXPECT(policy_action_name(policy, 0, NULL, 0, &len), POLICY_ERR_BUFFER_TOO_SMALL);
    EXPECT(len == strlen("torque") ? POLICY_OK : 1u, POLICY_OK);
    EXPECT(policy_action_name(policy, 0, name, 6, &len), POLICY_ERR_BUFFER_TOO_SMALL);
    EXPECT(policy_action_name(policy, 0, name, 7, &len), POLICY_OK);
    EXPECT(strcmp(name, "torque") == 0 ? POLICY_OK : 1u, POLICY_OK);
    EXPECT(policy_action_name(policy, 3, name, sizeof name, &len), POLICY_ERR_INDEX_OUT_OF_RANGE);
    EXPECT(policy_observation_name(policy, size, name, sizeof name, &len), POLICY_ERR_INDEX_OUT_OF_RANGE);
    EXPECT(policy_observation_name(policy, 6, name, sizeof name, &len), POLICY_OK);
    EXPECT(strcmp(name, "obs_6") == 0 ? POLICY_OK : 1u, POLICY_OK);

    /* messages */
    EXPECT(strcmp(policy_status_message(9999), "unknown status code") == 0 ? POLICY_OK : 1u, POLICY_OK);
    EXPECT(strcmp(policy_status_message(POLICY_OK), "ok") == 0 ? POLICY_OK : 1u, POLICY_OK);

    /* free, double free, use after free */
    EXPECT(policy_free(NULL), POLICY_ERR_NULL_HANDLE);
    EXPECT(policy_free(policy), POLICY_OK);
    EXPECT(policy_free(policy), POLICY_ERR_INVALID_HANDLE);
    EXPECT(policy_act(policy, observation, 7, action, 3), POLICY_ERR_INVALID_HANDLE);
    EXPECT(policy_observation_name(policy, 0, name, sizeof name, &len), POLICY_ERR_INVALID_HANDLE);

    if (failures == 0) {
        puts("all misuse checks passed");
    }
    return failures == 0 ? 0 : 1;
}
