//! policy-ffi
