//! The opaque handle: a never-reused, sparse id, not an address, and the registry of live
//! policies it names. A freed id is never given out again, so use after free and double free are
//! `POLICY_ERR_INVALID_HANDLE` whatever the allocator does with the freed memory (a registry of
//! addresses cannot tell a freed handle from a new one at the same address).
//!
//! Why ids and not generation-tagged slots: an id is one counter (2^64 loads before one could
//! repeat; a 32-bit target refuses loads after 2^32 - 1 of them), needs no slot table and no
//! generation arithmetic, and the C side sees the same opaque `PolicyHandle *`.
//!
//! Why sparse: the k-th load's id is `mix(key + k)`, a bijection of the machine word (a
//! multiply-xorshift finaliser) of a per-process random key plus the counter. Distinct loads get
//! distinct ids, never 0 (NULL), and a corrupted handle (a neighbour of a live one, an offset
//! pointer, a small integer, a random word) names a live policy with probability about
//! live / 2^64, where sequential ids made `h + 1` the next policy.
//!
//! The registry is a vector of `(id, policy)` sorted by id, read under a `RwLock`: a lookup is a
//! binary search over the live policies, typically one or two. Every allocation in it is
//! fallible (`try_reserve`), so running out of memory is `POLICY_ERR_OUT_OF_MEMORY`, never an
//! abort.

use std::sync::RwLock;

use policy_runtime::{ActError, Activation, Batch, BatchError, Kernel, Packed, Policy};

use crate::status::{
    policy_status, POLICY_ERR_INVALID_HANDLE, POLICY_ERR_NULL_HANDLE, POLICY_ERR_OUT_OF_MEMORY,
    POLICY_OK,
};

/// What C holds a pointer to (opaque; the pointer's value is an id, never dereferenced).
pub struct PolicyHandle {
    _opaque: [u8; 0],
}

/// A validated policy, the bytes it borrows and, on CPUs with AVX-512, its layers packed by
/// columns (`Policy::pack`: the same bits, faster), all owned.
pub struct Loaded {
    /// The policy, borrowing `bytes`.
    policy: Policy<'static>,
    /// The policy packed, borrowing `floats` (`None` where the row kernels are faster).
    packed: Option<Packed<'static, 'static>>,
    bytes: (*mut u8, usize, usize),
    floats: (*mut f32, usize, usize),
}

// SAFETY: the buffers are owned by `Loaded`, never mutated after loading, and freed only by its
// `drop`.
unsafe impl Send for Loaded {}
// SAFETY: `Policy` and `Packed` are immutable; `act` takes `&self`.
unsafe impl Sync for Loaded {}

/// A `Vec` taken apart: its pointer, length and capacity, freed by `free_parts`.
fn parts<T>(v: Vec<T>) -> (*mut T, usize, usize) {
    let mut v = std::mem::ManuallyDrop::new(v);
    (v.as_mut_ptr(), v.len(), v.capacity())
}

/// Frees what `parts` took apart.
///
/// # Safety
/// `parts` came from `parts` and nothing borrows the buffer any more.
unsafe fn free_parts<T>((ptr, len, capacity): (*mut T, usize, usize)) {
    // SAFETY: the caller's promise.
    drop(unsafe { Vec::from_raw_parts(ptr, len, capacity) });
}

impl Drop for Loaded {
    fn drop(&mut self) {
        // SAFETY: the parts of the `Vec`s that `Loaded::new` took apart; `policy` and `packed`,
        // their only borrowers, go away with `self`.
        unsafe {
            free_parts(self.floats);
            free_parts(self.bytes);
        }
    }
}

impl Loaded {
    /// Validates `bytes[start..]` and, where that is faster, packs it.
    fn new(bytes: Vec<u8>, start: usize) -> Result<Loaded, policy_status> {
        let bytes = parts(bytes);
        let start = start.min(bytes.1);
        // SAFETY: the buffer stays allocated, unmoved and unmutated until `Loaded::drop`.
        let borrowed: &'static [u8] =
            unsafe { std::slice::from_raw_parts(bytes.0.add(start), bytes.1 - start) };
        let policy = match Policy::parse(borrowed) {
            Ok(policy) => policy,
            Err(error) => {
                // SAFETY: the parts of `bytes`, which nothing borrows any more.
                unsafe { free_parts(bytes) };
                return Err(error.code());
            }
        };
        let mut loaded = Loaded {
            policy,
            packed: None,
            bytes,
            floats: parts(Vec::new()),
        };
        loaded.pack();
        Ok(loaded)
    }

    /// The policy (borrowing what `self` owns, for as long as `self` lives).
    pub fn policy(&self) -> Policy<'_> {
        self.policy
    }

    /// Packs the policy into a buffer of its own where that is faster: an AVX-512 CPU and ReLU
    /// hidden layers (whose zeros the columns kernel skips; what was measured). Packing is only
    /// for speed, so without memory for it the policy stays unpacked.
    fn pack(&mut self) {
        let hidden = self.policy.layers().count().saturating_sub(1);
        let relu = self
            .policy
            .layers()
            .take(hidden)
            .all(|l| l.activation == Activation::Relu);
        if Kernel::avx512().is_none() || !relu || self.packed.is_some() {
            return;
        }
        let mut floats: Vec<f32> = Vec::new();
        let len = self.policy.packed_len();
        if floats.try_reserve_exact(len).is_err() {
            return;
        }
        floats.resize(len, 0.0);
        // SAFETY: the old buffer is empty and borrowed by nothing (`packed` is `None`).
        unsafe { free_parts(std::mem::replace(&mut self.floats, parts(floats))) };
        let (ptr, len, _) = self.floats;
        // SAFETY: the buffer stays allocated and unmoved until `Loaded::drop`; this is its only
        // mutable borrow, and `Packed` reads it only after `pack` returns.
        let buffer: &'static mut [f32] = unsafe { std::slice::from_raw_parts_mut(ptr, len) };
        self.packed = self.policy.pack(buffer);
    }

    /// `Policy::act`, on the packed layout where there is one.
    pub fn act(&self, observation: &[f32], action: &mut [f32]) -> Result<(), ActError> {
        match &self.packed {
            Some(packed) => packed.act(observation, action),
            None => self.policy.act(observation, action),
        }
    }

    /// `Policy::act_batch`, on the packed layout where there is one.
    pub fn act_batch(
        &self,
        observations: &[f32],
        actions: &mut [f32],
        batch: Batch,
    ) -> Result<(), BatchError> {
        match &self.packed {
            Some(packed) => packed.act_batch(observations, actions, batch),
            None => self.policy.act_batch(observations, actions, batch),
        }
    }
}

/// The live policies sorted by id, and the loads counted so far.
struct Registry {
    loads: usize,
    live: Vec<(usize, Loaded)>,
}

static REGISTRY: RwLock<Registry> = RwLock::new(Registry {
    loads: 0,
    live: Vec::new(),
});

/// The per-process key of the ids: random (std's hasher keys come from the OS).
fn key() -> usize {
    use std::hash::{BuildHasher, Hasher};
    static KEY: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *KEY.get_or_init(|| {
        let random = std::collections::hash_map::RandomState::new()
            .build_hasher()
            .finish();
        random as usize
    })
}

/// A bijection of the machine word that scatters neighbours (splitmix64's finaliser; on 32-bit
/// targets murmur3's fmix32): each step, an odd multiply or an xorshift, is invertible.
fn mix(x: usize) -> usize {
    #[cfg(target_pointer_width = "64")]
    {
        let mut z = x as u64;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        (z ^ (z >> 31)) as usize
    }
    #[cfg(not(target_pointer_width = "64"))]
    {
        let mut z = x as u32;
        z = (z ^ (z >> 16)).wrapping_mul(0x85eb_ca6b);
        z = (z ^ (z >> 13)).wrapping_mul(0xc2b2_ae35);
        (z ^ (z >> 16)) as usize
    }
}

/// Validates `bytes[start..]` (the handle then owns `bytes`) and registers it under a new id.
pub fn register(bytes: Vec<u8>, start: usize) -> Result<*mut PolicyHandle, policy_status> {
    let loaded = Loaded::new(bytes, start)?;
    let mut registry = REGISTRY.write().unwrap_or_else(|e| e.into_inner());
    // the one load count whose id would be NULL is skipped; the count never wraps
    let mut loads = registry.loads.checked_add(1);
    if loads.is_some_and(|k| mix(key().wrapping_add(k)) == 0) {
        loads = loads.and_then(|k| k.checked_add(1));
    }
    let (Some(loads), Ok(())) = (loads, registry.live.try_reserve(1)) else {
        return Err(POLICY_ERR_OUT_OF_MEMORY);
    };
    let id = mix(key().wrapping_add(loads));
    registry.loads = loads;
    let at = registry.live.partition_point(|(live, _)| *live < id);
    registry.live.insert(at, (id, loaded));
    Ok(std::ptr::without_provenance_mut(id))
}

/// Runs `f` on the handle's policy if it is live (holding it live until `f` returns), else an
/// error status.
pub fn with_live(
    handle: *const PolicyHandle,
    f: impl FnOnce(&Loaded) -> policy_status,
) -> policy_status {
    if handle.is_null() {
        return POLICY_ERR_NULL_HANDLE;
    }
    let registry = REGISTRY.read().unwrap_or_else(|e| e.into_inner());
    match registry.find(handle) {
        Some(index) => f(&registry.live[index].1),
        None => POLICY_ERR_INVALID_HANDLE,
    }
}

/// Frees a live handle; a second free of the same handle is `POLICY_ERR_INVALID_HANDLE`.
pub fn release(handle: *mut PolicyHandle) -> policy_status {
    if handle.is_null() {
        return POLICY_ERR_NULL_HANDLE;
    }
    let mut registry = REGISTRY.write().unwrap_or_else(|e| e.into_inner());
    let Some(index) = registry.find(handle) else {
        return POLICY_ERR_INVALID_HANDLE;
    };
    let (_, loaded) = registry.live.remove(index);
    if registry.live.is_empty() {
        // Free the vector's buffer too: a program that frees every handle ends with nothing
        // allocated by this library.
        registry.live = Vec::new();
    }
    drop(registry);
    drop(loaded);
    POLICY_OK
}

impl Registry {
    /// The index in `live` of the handle's id, if it is live.
    fn find(&self, handle: *const PolicyHandle) -> Option<usize> {
        let id = handle.addr();
        self.live.binary_search_by_key(&id, |(id, _)| *id).ok()
    }
}
