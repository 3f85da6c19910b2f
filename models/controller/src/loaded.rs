//! The policy a library copy serves: loaded from `resources/` by the first fmi2Instantiate that
//! succeeds, shared by every instance of that copy, freed when the library is unloaded.

use crate::description::{describe, Strings};
use crate::resources::{Resources, POLICY_FILE};
use crate::MODEL_IDENTIFIER;
use fmi2_export::ModelDescription;
use policy_runtime::{LoadError, Policy};
use std::ffi::CString;
use std::path::Path;
use std::ptr::null_mut;
use std::sync::atomic::{AtomicPtr, Ordering};

/// A validated policy, its resources and the description generated for them.
pub struct Loaded {
    /// The model description (its strings point into `_strings`).
    pub description: ModelDescription,
    /// The policy, borrowing `bytes`.
    pub policy: Policy<'static>,
    /// modelDescription.xml of `description`, for `policy_controller_model_description`.
    pub xml: CString,
    bytes: Box<[u8]>,
    _strings: Strings,
}

static LOADED: AtomicPtr<Loaded> = AtomicPtr::new(null_mut());

impl Loaded {
    /// Validates the policy and generates its description (on an error nothing is kept).
    fn new(resources: Resources) -> Result<Box<Loaded>, String> {
        let bytes = resources.policy.into_boxed_slice();
        // SAFETY: the bytes live on the heap and do not move while the box is in `Loaded`, which
        // drops `policy` with them (and on an error `policy` is dropped before `bytes`).
        let view: &'static [u8] = unsafe { &*(&*bytes as *const [u8]) };
        let policy = Policy::parse(view).map_err(invalid)?;
        let mut strings = Strings::default();
        let description = describe(&policy, view, resources.sample_period, &mut strings)
            .map_err(|e| format!("resources/{POLICY_FILE}: {e}"))?;
        let xml = CString::new(fmi2_export::xml::render(&description))
            .map_err(|_| "the generated modelDescription.xml contains a NUL byte".to_string())?;
        Ok(Box::new(Loaded {
            description,
            policy,
            xml,
            bytes,
            _strings: strings,
        }))
    }

    fn serves(&self, resources: &Resources) -> bool {
        *self.bytes == *resources.policy && self.description.control_step == resources.sample_period
    }
}

/// The message for a policy file the runtime refuses.
fn invalid(e: LoadError) -> String {
    format!("resources/{POLICY_FILE} is not a valid policy file: {e}")
}

/// The loaded policy, if any. Valid until the library is unloaded (after every instance is
/// freed, as FMI requires).
pub fn current() -> Option<&'static Loaded> {
    // SAFETY: the pointer is NULL or a leaked box that only `unload` frees.
    unsafe { LOADED.load(Ordering::Acquire).as_ref() }
}

/// Loads the policy in `dir` into this library copy, or checks it is the one already loaded.
pub fn load(dir: &Path) -> Result<&'static Loaded, String> {
    let resources = Resources::read(dir)?;
    if let Some(loaded) = current().filter(|l| l.serves(&resources)) {
        return Ok(loaded);
    }
    let fresh = Loaded::new(resources.clone())?;
    let fresh = Box::into_raw(fresh);
    if LOADED
        .compare_exchange(null_mut(), fresh, Ordering::AcqRel, Ordering::Acquire)
        .is_err()
    {
        // SAFETY: `fresh` was never shared.
        drop(unsafe { Box::from_raw(fresh) });
    }
    match current() {
        Some(loaded) if loaded.serves(&resources) => Ok(loaded),
        Some(loaded) => Err(format!(
            "this copy of the {MODEL_IDENTIFIER} library already serves another policy ({}); \
             extract each controller FMU into its own folder",
            loaded.description.description
        )),
        None => Err("the policy could not be kept".into()),
    }
}

/// Frees the loaded policy when the library is unloaded (dlclose or process exit).
extern "C" fn unload() {
    let loaded = LOADED.swap(null_mut(), Ordering::AcqRel);
    if !loaded.is_null() {
        // SAFETY: the box was leaked by `load`; FMI requires every instance freed before unloading.
        drop(unsafe { Box::from_raw(loaded) });
    }
    crate::clear_reason();
}

#[used]
#[link_section = ".fini_array"]
static UNLOAD: extern "C" fn() = unload;
