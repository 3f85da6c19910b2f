/* policy_ffi.h: C ABI of policy-ffi. Generated from ffi/src (cbindgen, ffi/tests/header.rs); do not edit.
 * C90 or later, or C++. */
#ifndef POLICY_FFI_H
#define POLICY_FFI_H

#include <stddef.h>
#include <stdint.h>
#ifdef __cplusplus
extern "C" {
#endif

/**
 * Version of this C ABI; it changes whenever a function, a struct or a status code changes
 * meaning (2: handles are ids; `POLICY_ERR_OVERFLOW` and `POLICY_ERR_OUT_OF_MEMORY` added,
 * `POLICY_ERR_NON_FINITE_ACTION` narrowed to the action map). The shared library's SONAME is
 * `libpolicy_ffi.so.<this>`.
 */
#define POLICY_ABI_VERSION 2

/**
 * What C holds a pointer to (opaque; the pointer's value is an id, never dereferenced).
 */
typedef struct PolicyHandle PolicyHandle;

/**
 * What every function returns: `POLICY_OK` or the reason it failed (`policy_status_message`
 * describes each). The C name, in the style of rustls-ffi's `rustls_result`.
 */
typedef uint32_t policy_status;

/**
 * Success.
 */
#define POLICY_OK 0

/**
 * The file ends before the structure it declares does.
 */
#define POLICY_ERR_TRUNCATED 1

/**
 * The file does not start with the magic bytes `FPOL`.
 */
#define POLICY_ERR_BAD_MAGIC 2

/**
 * The file's format version is not the one this runtime reads.
 */
#define POLICY_ERR_UNSUPPORTED_VERSION 3

/**
 * The file's CRC-32 does not match its bytes.
 */
#define POLICY_ERR_CHECKSUM_MISMATCH 4

/**
 * The file sets flag bits this version does not know.
 */
#define POLICY_ERR_UNKNOWN_FLAGS 5

/**
 * The layer count is 0 or above the runtime's maximum (`format::MAX_LAYERS`).
 */
#define POLICY_ERR_BAD_LAYER_COUNT 6

/**
 * A layer width is 0 or above the runtime's maximum (`format::MAX_WIDTH`).
 */
#define POLICY_ERR_BAD_LAYER_WIDTH 7

/**
 * A layer has an unknown activation code.
 */
#define POLICY_ERR_UNKNOWN_ACTIVATION 8

/**
 * A weight or bias is NaN or infinite.
 */
#define POLICY_ERR_NON_FINITE_PARAMETER 9

/**
 * An observation mean is not finite, or a std is not finite and positive.
 */
#define POLICY_ERR_BAD_NORMALISATION 10

/**
 * An action range is not finite or has low > high.
 */
#define POLICY_ERR_BAD_ACTION_RANGE 11

/**
 * A name is not valid UTF-8, or contains a NUL byte (C would see a shorter string).
 */
#define POLICY_ERR_BAD_NAME 12

/**
 * Bytes follow the checksum.
 */
#define POLICY_ERR_TRAILING_BYTES 13

/**
 * The observation length is not the policy's observation size.
 */
#define POLICY_ERR_OBSERVATION_LENGTH 20

/**
 * The action length is not the policy's action size.
 */
#define POLICY_ERR_ACTION_LENGTH 21

/**
 * An observation value is NaN or infinite.
 */
#define POLICY_ERR_NON_FINITE_OBSERVATION 22

/**
 * An action came out infinite or NaN: the map of an unsquashed (identity) head onto the
 * action range overflowed.
 */
#define POLICY_ERR_NON_FINITE_ACTION 23

/**
 * A value inside the network (`stage` 0: the normalised observation, stage `l` in
 * 1..=L: layer `l`'s `W x + b`) is infinite or NaN: finite observations so large that
 * the arithmetic overflows, e.g. all `FLT_MAX` (`f32::MAX`).
 */
#define POLICY_ERR_OVERFLOW 24

/**
 * The handle argument is NULL.
 */
#define POLICY_ERR_NULL_HANDLE 30

/**
 * A pointer argument other than the handle is NULL.
 */
#define POLICY_ERR_NULL_ARGUMENT 31

/**
 * The handle is not a live one from `policy_load_*` (already freed, or never created).
 */
#define POLICY_ERR_INVALID_HANDLE 32

/**
 * The policy file could not be read.
 */
#define POLICY_ERR_IO 33

/**
 * The caller's buffer is too small (the needed length was still written).
 */
#define POLICY_ERR_BUFFER_TOO_SMALL 34

/**
 * The policy file carries no names.
 */
#define POLICY_ERR_NO_NAMES 35

/**
 * The index is not below the observation or action size.
 */
#define POLICY_ERR_INDEX_OUT_OF_RANGE 36

/**
 * The library panicked (a bug, or a broken contract the ABI cannot check); the call had no
 * effect and nothing was printed.
 */
#define POLICY_ERR_PANIC 37

/**
 * An allocation failed (or, on a 32-bit target, 2^32 - 1 handles were created); nothing was
 * loaded.
 */
#define POLICY_ERR_OUT_OF_MEMORY 38


/**
 * Returns `POLICY_ABI_VERSION` as compiled into the library (compare it with the header's).
 */
uint32_t policy_abi_version(void);

/**
 * The library version (e.g. "0.1.0"), a static NUL-terminated string.
 */
const char *policy_version(void);

/**
 * A static NUL-terminated English description of a status code (never NULL).
 */
const char *policy_status_message(policy_status status);

/**
 * Loads a policy from a copy of `len` bytes at `data`; on success `*out` is a new handle
 * (free it with `policy_free`), on failure `*out` is NULL (whenever `out` is not NULL). The
 * bytes are validated where they are before anything is allocated, so a `len` larger than any
 * policy costs nothing (no policy is longer than 167,823,444 bytes; only that many are looked at).
 *
 * # Safety
 * `data` must point to `len` readable bytes and `out` to a writable `PolicyHandle *`.
 */
policy_status policy_load_bytes(const uint8_t *data, size_t len, struct PolicyHandle **out);

/**
 * Loads a policy file; on success `*out` is a new handle (free it with `policy_free`), on
 * failure `*out` is NULL (whenever `out` is not NULL). At most one byte more than the largest
 * policy its header allows is read, so `/dev/zero` or an endless pipe cannot exhaust memory.
 *
 * # Safety
 * `path` must be a NUL-terminated string and `out` point to a writable `PolicyHandle *`.
 */
policy_status policy_load_file(const char *path, struct PolicyHandle **out);

/**
 * Frees a handle. NULL gives `POLICY_ERR_NULL_HANDLE`; a handle already freed gives
 * `POLICY_ERR_INVALID_HANDLE` (so does any pointer `policy_load_*` did not return).
 *
 * # Safety
 * No other requirement: every pointer value is checked against the live handles.
 */
policy_status policy_free(struct PolicyHandle *handle);

/**
 * Writes the number of values in an observation to `*size`.
 *
 * # Safety
 * `size` must point to a writable `size_t`.
 */
policy_status policy_observation_size(const struct PolicyHandle *handle, size_t *size);

/**
 * Writes the number of values in an action to `*size`.
 *
 * # Safety
 * `size` must point to a writable `size_t`.
 */
policy_status policy_action_size(const struct PolicyHandle *handle, size_t *size);

/**
 * Computes the action for an observation: `observation_len` must equal the observation size
 * and `action_len` the action size (checked before either buffer is touched). On AVX-512 CPUs
 * the policy was packed by columns at load (inputs that are zero after a ReLU cost nothing);
 * every CPU gives the same bits.
 *
 * # Safety
 * `observation` must point to `observation_len` readable floats, `action` to `action_len`
 * writable floats.
 */
policy_status policy_act(const struct PolicyHandle *handle,
                         const float *observation,
                         size_t observation_len,
                         float *action,
                         size_t action_len);

/**
 * Computes the actions of `rows` observations at once, the bits of `policy_act` on each:
 * observation i is read from `observations + i * observation_stride`, its action written to
 * `actions + i * action_stride` (strides in floats, at least the observation and action sizes).
 * Each block of a layer's rows is computed for a block of observations before the next is read
 * (policies packed at load, on AVX-512 CPUs, at most 256 wide: up to 64 rows for 8
 * observations; otherwise 16 observations in a 512-bit register's lanes on AVX-512 CPUs, or
 * about 16 KiB of weights for 8 observations). On an error, `*failed_row` (when not NULL) is the
 * first row `policy_act` would refuse, and the status is its error; the rows before it hold
 * their actions. `rows` 0 is `POLICY_OK`.
 *
 * # Safety
 * `observations` must point to `(rows - 1) * observation_stride + observation size` readable
 * floats and `actions` to `(rows - 1) * action_stride + action size` writable floats (when
 * `rows` > 0); `failed_row` must be NULL or point to a writable `size_t`.
 */
policy_status policy_act_batch(const struct PolicyHandle *handle,
                               const float *observations,
                               size_t rows,
                               size_t observation_stride,
                               float *actions,
                               size_t action_stride,
                               size_t *failed_row);

/**
 * Copies the name of observation `index` (its FMU variable) into `buffer` as a NUL-terminated
 * UTF-8 string and writes its length in bytes, without the NUL, to `*name_len`. If
 * `buffer_len` is too small, returns `POLICY_ERR_BUFFER_TOO_SMALL` with `*name_len` set, so a
 * call with `buffer` NULL and `buffer_len` 0 asks for the length.
 *
 * # Safety
 * `buffer` must point to `buffer_len` writable bytes (or be NULL with `buffer_len` 0) and
 * `name_len` to a writable `size_t`.
 */
policy_status policy_observation_name(const struct PolicyHandle *handle,
                                      size_t index,
                                      char *buffer,
                                      size_t buffer_len,
                                      size_t *name_len);

/**
 * Copies the name of action `index` (its FMU variable), as `policy_observation_name` does.
 *
 * # Safety
 * As for `policy_observation_name`.
 */
policy_status policy_action_name(const struct PolicyHandle *handle,
                                 size_t index,
                                 char *buffer,
                                 size_t buffer_len,
                                 size_t *name_len);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* POLICY_FFI_H */
