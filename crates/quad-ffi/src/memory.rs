//! Caller-provided memory: every object lives in an opaque, 8-byte aligned
//! C struct the caller allocates (statically, on its stack, or however it
//! likes). The Rust value sits behind a tag that says which kind of object
//! it is, so that a function refuses memory its init function did not fill
//! (`QUAD_STATUS_NOT_INITIALIZED`) instead of reading garbage.

use crate::status::{AbiResult, QuadStatus};
use core::mem::{align_of, size_of};

/// Alignment of every opaque object, bytes.
pub const QUAD_ALIGN: usize = 8;

/// The layout inside an opaque object: the tag, then the value.
#[repr(C)]
pub(crate) struct Slot<V> {
    tag: u64,
    value: V,
}

/// The tag of an invalidated object: no kind has it.
const NO_TAG: u64 = 0;

/// A Rust type that lives in an opaque C struct.
pub(crate) trait Object: Sized {
    /// The kind's tag (unique, non-zero).
    const TAG: u64;
    /// The C struct that holds it.
    type Opaque;
    /// Proof, evaluated at compile time for each target, that the opaque
    /// struct is large and aligned enough for the slot.
    const FITS: () = assert!(
        size_of::<Slot<Self>>() <= size_of::<Self::Opaque>()
            && align_of::<Slot<Self>>() <= align_of::<Self::Opaque>()
            && align_of::<Self::Opaque>() == QUAD_ALIGN
    );
}

/// Non-null and aligned for `X`, or the status saying which is wrong.
pub(crate) fn check_ptr<X>(p: *const X) -> AbiResult {
    if p.is_null() {
        Err(QuadStatus::NullPointer)
    } else if !p.is_aligned() {
        Err(QuadStatus::Misaligned)
    } else {
        Ok(())
    }
}

/// The input `*p`.
///
/// # Safety
/// A non-null, aligned `p` points to a readable `X`.
pub(crate) unsafe fn read<'a, X>(p: *const X) -> AbiResult<&'a X> {
    check_ptr(p)?;
    // SAFETY: checked non-null and aligned; readable by the contract.
    Ok(unsafe { &*p })
}

/// The output `*p`, checked before anything is computed.
pub(crate) fn out<X>(p: *mut X) -> AbiResult<*mut X> {
    check_ptr(p)?;
    Ok(p)
}

/// Writes `v` to an output checked by [`out`].
///
/// # Safety
/// `p` passed [`out`] and points to writable memory for an `X`.
pub(crate) unsafe fn put<X>(p: *mut X, v: X) {
    // SAFETY: by the contract.
    unsafe { p.write(v) }
}

/// Builds a `V` with `make` into the caller's opaque object at `p` of
/// `size` bytes. The object is marked not initialized before `make` runs
/// (so `make` reads the other arguments), so that a failed init leaves
/// nothing usable behind.
///
/// # Safety
/// A non-null, aligned `p` points to `size` writable bytes.
pub(crate) unsafe fn init<V: Object>(
    p: *mut V::Opaque,
    size: usize,
    make: impl FnOnce() -> AbiResult<V>,
) -> AbiResult {
    // SAFETY: by the contract; the value is written whole into the slot
    // `init_in_place` checked.
    unsafe {
        init_in_place(p, size, |v: *mut V| {
            let value = make()?;
            v.write(value);
            Ok(())
        })
    }
}

/// Builds a `V` in place in the caller's opaque object at `p` of `size`
/// bytes: as [`init`], but `build` writes the value through the pointer it
/// is given (e.g. an unconfigured controller, then configured through
/// `&mut`), so a large object is never returned by value and moved (each
/// move is another copy of it on the stack). The object is tagged only when
/// `build` succeeds.
///
/// # Safety
/// A non-null, aligned `p` points to `size` writable bytes; `build` leaves
/// a valid `V` at the pointer when it returns `Ok`.
pub(crate) unsafe fn init_in_place<V: Object>(
    p: *mut V::Opaque,
    size: usize,
    build: impl FnOnce(*mut V) -> AbiResult,
) -> AbiResult {
    #[allow(clippy::let_unit_value)]
    let () = V::FITS;
    check_ptr(p)?;
    if size < size_of::<Slot<V>>() {
        return Err(QuadStatus::BufferTooSmall);
    }
    let slot = p.cast::<Slot<V>>();
    // SAFETY: non-null, aligned for the slot (FITS), and `size` bytes,
    // enough for it, are writable by the contract.
    unsafe { core::ptr::addr_of_mut!((*slot).tag).write(NO_TAG) };
    build(unsafe { core::ptr::addr_of_mut!((*slot).value) })?;
    // SAFETY: as above.
    unsafe { core::ptr::addr_of_mut!((*slot).tag).write(V::TAG) };
    Ok(())
}

/// The value in an initialized object.
///
/// # Safety
/// A non-null, aligned `p` points to an opaque object of type `V::Opaque`
/// (its first 8 bytes readable; all of it when the tag matches), not
/// aliased for the lifetime of the reference.
pub(crate) unsafe fn get<'a, V: Object>(p: *const V::Opaque) -> AbiResult<&'a V> {
    check_ptr(p)?;
    let slot = p.cast::<Slot<V>>();
    // SAFETY: non-null and aligned; the tag is the first field.
    let tag = unsafe { core::ptr::addr_of!((*slot).tag).read() };
    if tag != V::TAG {
        return Err(QuadStatus::NotInitialized);
    }
    // SAFETY: the tag says init wrote a `V` here.
    Ok(unsafe { &(*slot).value })
}

/// [`get`], mutable.
///
/// # Safety
/// As [`get`], and writable.
pub(crate) unsafe fn get_mut<'a, V: Object>(p: *mut V::Opaque) -> AbiResult<&'a mut V> {
    // SAFETY: by the contract; `get` checked the tag.
    unsafe { get::<V>(p)? };
    // SAFETY: as in `get`, and the contract gives exclusive access.
    Ok(unsafe { &mut (*p.cast::<Slot<V>>()).value })
}

/// Declares the Rust types that live in opaque C structs, with their tags.
macro_rules! objects {
    ($scalar:ty; $($ty:ty => $opaque:ty, $tag:expr;)*) => {$(
        impl $crate::memory::Object for $ty {
            const TAG: u64 = 0x5155_4144_0000_0000
                | ((core::mem::size_of::<$scalar>() as u64) << 16)
                | $tag;
            type Opaque = $opaque;
        }
    )*};
}
pub(crate) use objects;
