//! The opaque handle: a copy of the file's bytes and the policy borrowing them, plus the registry
//! of live handles that turns use-after-free and double free into `POLICY_ERR_INVALID_HANDLE`.

use std::collections::BTreeSet;
use std::sync::RwLock;

use policy_runtime::{LoadError, Policy};

use crate::status::{POLICY_ERR_INVALID_HANDLE, POLICY_ERR_NULL_HANDLE, POLICY_OK};

/// A loaded policy (opaque to C).
pub struct PolicyHandle {
    policy: Policy<'static>,
    bytes: *mut [u8],
}

// SAFETY: the bytes are owned by the handle, never mutated, and freed only by `release`.
unsafe impl Send for PolicyHandle {}
// SAFETY: `Policy` is immutable; `act` takes `&self`.
unsafe impl Sync for PolicyHandle {}

impl PolicyHandle {
    /// Takes ownership of `bytes` and validates them.
    fn new(bytes: Vec<u8>) -> Result<PolicyHandle, LoadError> {
        let bytes: *mut [u8] = Box::into_raw(bytes.into_boxed_slice());
        // SAFETY: `bytes` stays allocated until `drop`, which is the last use of `policy`.
        let borrowed: &'static [u8] = unsafe { &*bytes };
        match Policy::parse(borrowed) {
            Ok(policy) => Ok(PolicyHandle { policy, bytes }),
            Err(error) => {
                // SAFETY: from `Box::into_raw` above; `borrowed` is not used again.
                drop(unsafe { Box::from_raw(bytes) });
                Err(error)
            }
        }
    }

    /// The validated policy.
    pub fn policy(&self) -> &Policy<'static> {
        &self.policy
    }
}

impl Drop for PolicyHandle {
    fn drop(&mut self) {
        // SAFETY: from `Box::into_raw` in `new`; the handle, and so `policy`, is going away.
        drop(unsafe { Box::from_raw(self.bytes) });
    }
}

/// Addresses of the handles that `register` gave out and `release` has not yet freed.
static LIVE: RwLock<BTreeSet<usize>> = RwLock::new(BTreeSet::new());

/// Loads `bytes` into a new live handle.
pub fn register(bytes: Vec<u8>) -> Result<*mut PolicyHandle, LoadError> {
    let handle = Box::into_raw(Box::new(PolicyHandle::new(bytes)?));
    LIVE.write()
        .unwrap_or_else(|e| e.into_inner())
        .insert(handle as usize);
    Ok(handle)
}

/// Runs `f` on the handle if it is live (holding it live until `f` returns), else an error status.
pub fn with_live(handle: *const PolicyHandle, f: impl FnOnce(&PolicyHandle) -> u32) -> u32 {
    if handle.is_null() {
        return POLICY_ERR_NULL_HANDLE;
    }
    let live = LIVE.read().unwrap_or_else(|e| e.into_inner());
    if !live.contains(&(handle as usize)) {
        return POLICY_ERR_INVALID_HANDLE;
    }
    // SAFETY: live handles are valid `Box<PolicyHandle>`s, and `release` waits for this read lock.
    f(unsafe { &*handle })
}

/// Frees a live handle; a second free of the same handle is `POLICY_ERR_INVALID_HANDLE`.
pub fn release(handle: *mut PolicyHandle) -> u32 {
    if handle.is_null() {
        return POLICY_ERR_NULL_HANDLE;
    }
    let mut live = LIVE.write().unwrap_or_else(|e| e.into_inner());
    if !live.remove(&(handle as usize)) {
        return POLICY_ERR_INVALID_HANDLE;
    }
    if live.is_empty() {
        // Drop the set's last (empty) node too: a program that frees every handle ends with
        // nothing allocated by this library.
        *live = BTreeSet::new();
    }
    // SAFETY: it was live, so it came from `Box::into_raw` in `register` and is freed only here.
    drop(unsafe { Box::from_raw(handle) });
    POLICY_OK
}
