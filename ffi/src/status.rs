//! The status codes, from one table: 0 is success; 1..=13 and 20..=24 are the runtime's
//! `LoadError` and `ActError` codes (its `for_each_error!` table), 30.. errors of the C ABI
//! itself (listed here). The table generates the constants, `message()`, and [`STATUSES`],
//! from which `tests/header.rs` writes the header's `#define`s (cbindgen does not expand macros).

/// What every function returns: `POLICY_OK` or the reason it failed (`policy_status_message`
/// describes each). The C name, in the style of rustls-ffi's `rustls_result`.
#[allow(non_camel_case_types)]
pub type policy_status = u32;

/// One status code as the header declares it.
#[derive(Clone, Copy, Debug)]
pub struct Status {
    /// The C constant, e.g. `POLICY_ERR_TRUNCATED`.
    pub name: &'static str,
    /// Its value.
    pub code: policy_status,
    /// What `policy_status_message` returns for it (without the NUL).
    pub message: &'static str,
    /// Its documentation, one string per line (as rustdoc keeps them, with the leading space).
    pub doc: &'static [&'static str],
}

/// Expands the C ABI's own codes (`abi { ... }`) and the runtime's table into the constants,
/// [`STATUSES`] and `message()`.
macro_rules! statuses {
    (
        abi {$(
            $(#[doc = $doc:literal])*
            $name:ident = $code:literal, $message:literal;
        )*}
        $(
            $(#[doc = $enum_doc:literal])*
            enum $enum:ident {$(
                $(#[doc = $error_doc:literal])*
                #[error($display:literal)]
                $variant:ident { $($fields:tt)* }
                    = $error_code:literal, $error_name:ident, $error_message:literal;
            )*}
        )*
    ) => {
        $(
            $(#[doc = $doc])*
            pub const $name: policy_status = $code;
        )*
        $($(
            $(#[doc = $error_doc])*
            pub const $error_name: policy_status = $error_code;
        )*)*

        /// Every status code, the ABI's own first, then the runtime's.
        pub const STATUSES: &[Status] = &[
            $(Status {
                name: stringify!($name),
                code: $code,
                message: $message,
                doc: &[$($doc),*],
            },)*
            $($(Status {
                name: stringify!($error_name),
                code: $error_code,
                message: $error_message,
                doc: &[$($error_doc),*],
            },)*)*
        ];

        /// A static, NUL-terminated description of a status code.
        pub fn message(status: policy_status) -> &'static str {
            match status {
                $($code => concat!($message, "\0"),)*
                $($($error_code => concat!($error_message, "\0"),)*)*
                _ => "unknown status code\0",
            }
        }
    };
}

policy_runtime::for_each_error!(statuses { abi {
    /// Success.
    POLICY_OK = 0, "ok";
    /// The handle argument is NULL.
    POLICY_ERR_NULL_HANDLE = 30, "handle is NULL";
    /// A pointer argument other than the handle is NULL.
    POLICY_ERR_NULL_ARGUMENT = 31, "pointer argument is NULL";
    /// The handle is not a live one from `policy_load_*` (already freed, or never created).
    POLICY_ERR_INVALID_HANDLE = 32, "handle is not live (freed or never created)";
    /// The policy file could not be read.
    POLICY_ERR_IO = 33, "policy file could not be read";
    /// The caller's buffer is too small (the needed length was still written).
    POLICY_ERR_BUFFER_TOO_SMALL = 34, "buffer too small";
    /// The policy file carries no names.
    POLICY_ERR_NO_NAMES = 35, "policy file carries no names";
    /// The index is not below the observation or action size.
    POLICY_ERR_INDEX_OUT_OF_RANGE = 36, "index out of range";
    /// The library panicked (a bug, or a broken contract the ABI cannot check); the call had no
    /// effect and nothing was printed.
    POLICY_ERR_PANIC = 37, "internal error (panic)";
    /// An allocation failed (or, on a 32-bit target, 2^32 - 1 handles were created); nothing was
    /// loaded.
    POLICY_ERR_OUT_OF_MEMORY = 38, "out of memory";
}});
