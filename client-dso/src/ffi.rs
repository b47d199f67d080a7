//! The C ABI (`include/vtex.h`): the only unsafe code of the crate.
//!
//! Every exported function runs its body through [`boundary`], which catches
//! panics (none may cross into the renderer) and, through [`status_of`],
//! turns errors into a status code plus this thread's last-error message.
//! Raw pointers become references in the few helpers below, each checked for
//! NULL (and alignment) first.

use std::cell::RefCell;
use std::ffi::{CStr, CString, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::time::Duration;

use vtex_proto::pb;
use vtex_proto::tiling::WrapMode;

use crate::client::{Client, DEFAULT_CACHE_BYTES, DEFAULT_DEADLINE, Options, Texture};
use crate::colour::Output;
use crate::error::{Error, Result, Status};
use crate::filter::{Filter, Settings};
use crate::footprint::{DEFAULT_MAX_ANISOTROPY, Quad, quad_from_derivatives};

/// `VTEX_ABI_VERSION` of the header this library implements.
pub const ABI_VERSION: u32 = 2;

/// `vtex_options`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct COptions {
    pub struct_size: u32,
    pub deadline_ms: u32,
    pub cache_bytes: u64,
    pub max_anisotropy: f64,
}

/// `vtex_lookup_options`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct CLookupOptions {
    pub struct_size: u32,
    pub output: i32,
    pub width: f64,
    pub max_anisotropy: f64,
}

/// `VTEX_OUTPUT_LINEAR`, `VTEX_OUTPUT_ENCODED`.
const OUTPUT_LINEAR: i32 = 0;
const OUTPUT_ENCODED: i32 = 1;

fn default_lookup_options() -> CLookupOptions {
    CLookupOptions {
        struct_size: std::mem::size_of::<CLookupOptions>() as u32,
        output: OUTPUT_LINEAR,
        width: 1.0,
        max_anisotropy: 0.0,
    }
}

/// The settings of one call: `options` NULL means every default; a zero (or
/// unusable) cap means the client's.
fn settings(client: &Client, filter: &str, options: Option<&CLookupOptions>) -> Result<Settings> {
    let filter = Filter::parse(filter)?;
    let given = options.copied().unwrap_or_else(default_lookup_options);
    if given.struct_size as usize != std::mem::size_of::<CLookupOptions>() {
        return Err(Error::InvalidArgument(format!(
            "options.struct_size is {}, this library's vtex_lookup_options has {} bytes \
             (initialise it with vtex_lookup_options_default)",
            given.struct_size,
            std::mem::size_of::<CLookupOptions>()
        )));
    }
    let output = match given.output {
        OUTPUT_LINEAR => Output::Linear,
        OUTPUT_ENCODED => Output::Encoded,
        other => {
            return Err(Error::InvalidArgument(format!(
                "options.output = {other} is not a VTEX_OUTPUT_*"
            )));
        }
    };
    if !(given.width.is_finite() && given.width >= 0.0) {
        return Err(Error::InvalidArgument(format!(
            "options.width = {} must be finite and >= 0",
            given.width
        )));
    }
    let max_anisotropy = if given.max_anisotropy >= 1.0 && given.max_anisotropy.is_finite() {
        given.max_anisotropy
    } else {
        client.max_anisotropy()?
    };
    Ok(Settings {
        filter,
        width: given.width,
        max_anisotropy,
        output,
    })
}

/// `vtex_texture_info`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct CTextureInfo {
    pub texture_id: u64,
    pub width: f64,
    pub height: f64,
    pub tile_size: u32,
    pub gutter: u32,
    pub max_level: u32,
    pub wrap_u: i32,
    pub wrap_v: i32,
}

/// `vtex_stats`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct CStats {
    pub open_calls: u64,
    pub get_tiles_calls: u64,
    pub tiles_fetched: u64,
    pub batches: u64,
    pub lookups: u64,
    pub nonfinite_lookups: u64,
    pub cache_hits: u64,
    pub cache_misses: u64,
    pub cache_evictions: u64,
    pub cache_resident_tiles: u64,
    pub cache_resident_bytes: u64,
    pub cache_budget_bytes: u64,
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_last_error(message: String) {
    let message = CString::new(message.replace('\0', " ")).unwrap_or_default();
    // A thread being torn down has no last error to keep.
    let _ = LAST_ERROR.try_with(|e| *e.borrow_mut() = message);
}

/// Runs an exported function's body: a panic becomes `on_panic` (and a
/// last-error message) instead of unwinding into C.
fn boundary<T>(on_panic: T, body: impl FnOnce() -> T) -> T {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(value) => value,
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            set_last_error(format!("internal error (a bug in vtex): {what}"));
            on_panic
        }
    }
}

/// The status of a call; errors also set this thread's last error, success clears it.
fn status_of(result: Result<()>) -> i32 {
    match result {
        Ok(()) => {
            let _ = LAST_ERROR.try_with(|e| {
                if !e.borrow().is_empty() {
                    *e.borrow_mut() = CString::default();
                }
            });
            Status::Ok as i32
        }
        Err(e) => {
            set_last_error(e.to_string());
            e.status() as i32
        }
    }
}

fn guard(body: impl FnOnce() -> Result<()>) -> i32 {
    boundary(Status::Internal as i32, || status_of(body()))
}

/// # Safety
/// `p` is NULL or a NUL-terminated string that lives for `'a`.
unsafe fn text<'a>(p: *const c_char, name: &'static str) -> Result<&'a str> {
    if p.is_null() {
        return Err(Error::NullPointer(name));
    }
    // SAFETY: non-NULL, and the caller promises a NUL-terminated string.
    let s = unsafe { CStr::from_ptr(p) };
    s.to_str()
        .map_err(|_| Error::InvalidArgument(format!("`{name}` is not UTF-8")))
}

/// # Safety
/// `p` is NULL or points to a `T` that lives, unaliased by writers, for `'a`.
unsafe fn reference<'a, T>(p: *const T, name: &'static str) -> Result<&'a T> {
    if p.is_null() {
        return Err(Error::NullPointer(name));
    }
    if !p.is_aligned() {
        return Err(Error::InvalidArgument(format!("`{name}` is misaligned")));
    }
    // SAFETY: non-NULL and aligned; the caller promises a live `T`.
    Ok(unsafe { &*p })
}

/// # Safety
/// As [`reference`]; NULL is `None`.
unsafe fn optional<'a, T>(p: *const T, name: &'static str) -> Result<Option<&'a T>> {
    if p.is_null() {
        return Ok(None);
    }
    // SAFETY: non-NULL; the caller's promise is passed on.
    unsafe { reference(p, name) }.map(Some)
}

/// # Safety
/// `p` is NULL or valid for writing one `T`.
unsafe fn write<T>(p: *mut T, value: T, name: &'static str) -> Result<()> {
    if p.is_null() {
        return Err(Error::NullPointer(name));
    }
    if !p.is_aligned() {
        return Err(Error::InvalidArgument(format!("`{name}` is misaligned")));
    }
    // SAFETY: non-NULL and aligned; the caller promises it is writable.
    unsafe { p.write(value) };
    Ok(())
}

fn check_len<T>(n: usize, name: &'static str) -> Result<()> {
    if n > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return Err(Error::InvalidArgument(format!(
            "`{name}` is too long ({n} items)"
        )));
    }
    Ok(())
}

/// # Safety
/// When `n > 0`, `p` is NULL or points to `n` readable `T`s that no one
/// writes for `'a`.
unsafe fn slice<'a, T>(p: *const T, n: usize, name: &'static str) -> Result<&'a [T]> {
    if n == 0 {
        return Ok(&[]);
    }
    check_len::<T>(n, name)?;
    if p.is_null() {
        return Err(Error::NullPointer(name));
    }
    if !p.is_aligned() {
        return Err(Error::InvalidArgument(format!("`{name}` is misaligned")));
    }
    // SAFETY: non-NULL, aligned, size checked; the caller promises `n` items.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// # Safety
/// When `n > 0`, `p` is NULL or points to `n` writable `T`s that nothing
/// else accesses for `'a`.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, name: &'static str) -> Result<&'a mut [T]> {
    if n == 0 {
        return Ok(&mut []);
    }
    check_len::<T>(n, name)?;
    if p.is_null() {
        return Err(Error::NullPointer(name));
    }
    if !p.is_aligned() {
        return Err(Error::InvalidArgument(format!("`{name}` is misaligned")));
    }
    // SAFETY: non-NULL, aligned, size checked; the caller promises `n`
    // exclusive items.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

fn wrap_mode(code: i32, name: &'static str) -> Result<Option<WrapMode>> {
    pb::Wrap::try_from(code)
        .map(pb::Wrap::mode)
        .map_err(|_| Error::InvalidArgument(format!("`{name}` = {code} is not a vtex_wrap")))
}

fn default_options() -> COptions {
    COptions {
        struct_size: std::mem::size_of::<COptions>() as u32,
        deadline_ms: DEFAULT_DEADLINE.as_millis() as u32,
        cache_bytes: DEFAULT_CACHE_BYTES,
        max_anisotropy: DEFAULT_MAX_ANISOTROPY,
    }
}

#[unsafe(no_mangle)]
pub extern "C" fn vtex_abi_version() -> u32 {
    boundary(0, || ABI_VERSION)
}

/// # Safety
/// See `vtex.h`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vtex_options_default(out: *mut COptions) -> i32 {
    // SAFETY: `out` is checked by `write`; the caller promises it is writable.
    guard(|| unsafe { write(out, default_options(), "out") })
}

/// # Safety
/// See `vtex.h`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vtex_connect(
    endpoint: *const c_char,
    options: *const COptions,
    out: *mut *mut Client,
) -> i32 {
    guard(|| {
        if out.is_null() {
            return Err(Error::NullPointer("out"));
        }
        let endpoint = if endpoint.is_null() {
            None
        } else {
            // SAFETY: non-NULL; the caller promises a NUL-terminated string.
            Some(unsafe { text(endpoint, "endpoint") }?.to_owned())
        };
        let given = if options.is_null() {
            default_options()
        } else {
            // SAFETY: non-NULL; the caller promises a live vtex_options.
            *unsafe { reference(options, "options") }?
        };
        if given.struct_size as usize != std::mem::size_of::<COptions>() {
            return Err(Error::InvalidArgument(format!(
                "options.struct_size is {}, this library's vtex_options has {} bytes \
                 (initialise it with vtex_options_default)",
                given.struct_size,
                std::mem::size_of::<COptions>()
            )));
        }
        let defaults = Options::default();
        let options = Options {
            endpoint,
            deadline: match given.deadline_ms {
                0 => defaults.deadline,
                ms => Duration::from_millis(ms as u64),
            },
            cache_bytes: match given.cache_bytes {
                0 => defaults.cache_bytes,
                bytes => bytes,
            },
            max_anisotropy: if given.max_anisotropy >= 1.0 && given.max_anisotropy.is_finite() {
                given.max_anisotropy
            } else {
                defaults.max_anisotropy
            },
        };
        let client = Box::new(Client::connect(options)?);
        // SAFETY: checked non-NULL above; the caller promises it is writable.
        unsafe { write(out, Box::into_raw(client), "out") }
    })
}

/// # Safety
/// See `vtex.h`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vtex_close(client: *mut Client) -> i32 {
    guard(|| {
        if !client.is_null() {
            // SAFETY: the caller hands back a pointer from vtex_connect, once,
            // with no call on it running or to come.
            drop(unsafe { Box::from_raw(client) });
        }
        Ok(())
    })
}

/// # Safety
/// See `vtex.h`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vtex_set_deadline_ms(client: *mut Client, deadline_ms: u32) -> i32 {
    guard(|| {
        // SAFETY: checked for NULL; the caller promises a live client.
        let client = unsafe { reference(client, "client") }?;
        client.set_deadline(Duration::from_millis(deadline_ms as u64))
    })
}

/// # Safety
/// See `vtex.h`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vtex_bind(
    client: *mut Client,
    name: *const c_char,
    wrap_u: i32,
    wrap_v: i32,
    out: *mut *const Texture,
) -> i32 {
    guard(|| {
        // SAFETY: each pointer is checked for NULL; the caller promises they
        // are live (see vtex.h).
        let (client, name) = unsafe { (reference(client, "client")?, text(name, "name")?) };
        if out.is_null() {
            return Err(Error::NullPointer("out"));
        }
        let texture = client.bind(
            name,
            wrap_mode(wrap_u, "wrap_u")?,
            wrap_mode(wrap_v, "wrap_v")?,
        )?;
        // The client keeps its own Arc until it is closed.
        let pointer = Arc::as_ptr(&texture);
        // SAFETY: checked non-NULL above; the caller promises it is writable.
        unsafe { write(out, pointer, "out") }
    })
}

/// # Safety
/// See `vtex.h`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vtex_texture_describe(
    texture: *const Texture,
    out: *mut CTextureInfo,
) -> i32 {
    guard(|| {
        // SAFETY: checked for NULL; the caller promises a texture of a live client.
        let texture = unsafe { reference(texture, "texture") }?;
        let l = &texture.layout;
        let [wu, wv] = l.wrap().map(|w| pb::Wrap::from(w) as i32);
        let info = CTextureInfo {
            texture_id: texture.id,
            width: l.width(),
            height: l.height(),
            tile_size: l.tile_size(),
            gutter: l.gutter(),
            max_level: l.max_level(),
            wrap_u: wu,
            wrap_v: wv,
        };
        // SAFETY: checked by `write`; the caller promises it is writable.
        unsafe { write(out, info, "out") }
    })
}

/// Runs a lookup; if it fails (or panics), every result is (0,0,0,0), as the
/// header promises, rather than whatever the caller's buffer held.
fn zeroed_on_failure(
    out: &mut [[f32; 4]],
    lookup: impl FnOnce(&mut [[f32; 4]]) -> Result<()>,
) -> Result<()> {
    let outcome = catch_unwind(AssertUnwindSafe(|| lookup(&mut *out)));
    if !matches!(outcome, Ok(Ok(()))) {
        out.fill([0.0; 4]);
    }
    match outcome {
        Ok(result) => result,
        Err(panic) => std::panic::resume_unwind(panic),
    }
}

/// # Safety
/// See `vtex.h`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vtex_lookup_options_default(out: *mut CLookupOptions) -> i32 {
    // SAFETY: `out` is checked by `write`; the caller promises it is writable.
    guard(|| unsafe { write(out, default_lookup_options(), "out") })
}

/// # Safety
/// See `vtex.h`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vtex_lookup_quads(
    client: *mut Client,
    texture: *const Texture,
    filter: *const c_char,
    n: usize,
    quads: *const f64,
    rgba: *mut f32,
) -> i32 {
    // SAFETY: the same contract, with no options.
    unsafe { vtex_lookup_quads_with(client, texture, filter, std::ptr::null(), n, quads, rgba) }
}

/// # Safety
/// See `vtex.h`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vtex_lookup_quads_with(
    client: *mut Client,
    texture: *const Texture,
    filter: *const c_char,
    options: *const CLookupOptions,
    n: usize,
    quads: *const f64,
    rgba: *mut f32,
) -> i32 {
    guard(|| {
        // SAFETY: every pointer is checked for NULL (and the arrays for size
        // and alignment); the caller promises they are live, `quads` holds
        // 8·n doubles and `rgba` room for 4·n floats, not overlapping.
        let (client, texture, filter, options, quads, out) = unsafe {
            (
                reference(client, "client")?,
                reference(texture, "texture")?,
                text(filter, "filter")?,
                optional(options, "options")?,
                slice(quads.cast::<Quad>(), n, "quads")?,
                slice_mut(rgba.cast::<[f32; 4]>(), n, "rgba")?,
            )
        };
        zeroed_on_failure(out, |out| {
            let settings = settings(client, filter, options)?;
            client.lookup_with(texture, &settings, quads, out)
        })
    })
}

/// # Safety
/// See `vtex.h`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vtex_lookup_derivs(
    client: *mut Client,
    texture: *const Texture,
    filter: *const c_char,
    n: usize,
    uv: *const f64,
    derivs: *const f64,
    rgba: *mut f32,
) -> i32 {
    // SAFETY: the same contract, with no options.
    unsafe {
        vtex_lookup_derivs_with(
            client,
            texture,
            filter,
            std::ptr::null(),
            n,
            uv,
            derivs,
            rgba,
        )
    }
}

/// # Safety
/// See `vtex.h`.
#[allow(clippy::too_many_arguments)]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vtex_lookup_derivs_with(
    client: *mut Client,
    texture: *const Texture,
    filter: *const c_char,
    options: *const CLookupOptions,
    n: usize,
    uv: *const f64,
    derivs: *const f64,
    rgba: *mut f32,
) -> i32 {
    guard(|| {
        // SAFETY: as in vtex_lookup_quads_with; `uv` holds 2·n doubles and
        // `derivs` 4·n.
        let (client, texture, filter, options, uv, derivs, out) = unsafe {
            (
                reference(client, "client")?,
                reference(texture, "texture")?,
                text(filter, "filter")?,
                optional(options, "options")?,
                slice(uv.cast::<[f64; 2]>(), n, "uv")?,
                slice(derivs.cast::<[f64; 4]>(), n, "derivs")?,
                slice_mut(rgba.cast::<[f32; 4]>(), n, "rgba")?,
            )
        };
        zeroed_on_failure(out, |out| {
            let settings = settings(client, filter, options)?;
            let quads: Vec<Quad> = uv
                .iter()
                .zip(derivs)
                .map(|(p, d)| quad_from_derivatives(*p, [d[0], d[1]], [d[2], d[3]]))
                .collect();
            client.lookup_with(texture, &settings, &quads, out)
        })
    })
}

/// # Safety
/// See `vtex.h`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vtex_get_stats(client: *mut Client, out: *mut CStats) -> i32 {
    guard(|| {
        // SAFETY: checked for NULL; the caller promises a live client.
        let s = unsafe { reference(client, "client") }?.stats()?;
        let stats = CStats {
            open_calls: s.open_calls,
            get_tiles_calls: s.get_tiles_calls,
            tiles_fetched: s.tiles_fetched,
            batches: s.batches,
            lookups: s.lookups,
            nonfinite_lookups: s.nonfinite_lookups,
            cache_hits: s.cache.hits,
            cache_misses: s.cache.misses,
            cache_evictions: s.cache.evictions,
            cache_resident_tiles: s.cache.resident_tiles,
            cache_resident_bytes: s.cache.resident_bytes,
            cache_budget_bytes: s.cache.budget_bytes,
        };
        // SAFETY: checked by `write`; the caller promises it is writable.
        unsafe { write(out, stats, "out") }
    })
}

#[unsafe(no_mangle)]
pub extern "C" fn vtex_last_error() -> *const c_char {
    boundary(c"".as_ptr(), || {
        LAST_ERROR
            .try_with(|e| e.borrow().as_ptr())
            .unwrap_or(c"".as_ptr())
    })
}

#[unsafe(no_mangle)]
pub extern "C" fn vtex_status_name(status: i32) -> *const c_char {
    boundary(c"VTEX_ERR_INTERNAL".as_ptr(), || {
        Status::from_code(status).map_or(c"unknown status".as_ptr(), |s| s.c_name().as_ptr())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn last_error() -> String {
        // SAFETY: vtex_last_error never returns NULL and the string lives
        // until this thread's next vtex call.
        unsafe { CStr::from_ptr(vtex_last_error()) }
            .to_string_lossy()
            .into_owned()
    }

    #[test]
    fn a_panic_becomes_a_status_and_a_message() {
        let status = guard(|| panic!("boom"));
        assert_eq!(status, Status::Internal as i32);
        assert!(last_error().contains("boom"), "{}", last_error());
        // A later success clears the message.
        assert_eq!(guard(|| Ok(())), Status::Ok as i32);
        assert_eq!(last_error(), "");
    }

    #[test]
    fn errors_set_the_message_of_their_thread_only() {
        let status = guard(|| Err(Error::UnknownFilter("gauss".into())));
        assert_eq!(status, Status::UnknownFilter as i32);
        assert!(last_error().contains("gauss"));
        let other = std::thread::spawn(last_error).join().unwrap();
        assert_eq!(other, "");
    }

    #[test]
    fn null_arguments_are_refused() {
        // SAFETY: NULL pointers are what is being tested; nothing is dereferenced.
        unsafe {
            assert_eq!(
                vtex_options_default(std::ptr::null_mut()),
                Status::NullPointer as i32
            );
            assert_eq!(
                vtex_connect(std::ptr::null(), std::ptr::null(), std::ptr::null_mut()),
                Status::NullPointer as i32
            );
            assert_eq!(vtex_close(std::ptr::null_mut()), Status::Ok as i32);
            let mut out = std::ptr::null();
            assert_eq!(
                vtex_bind(std::ptr::null_mut(), c"x".as_ptr(), 0, 0, &mut out),
                Status::NullPointer as i32
            );
        }
        assert!(last_error().contains("client"), "{}", last_error());
    }

    #[test]
    fn status_names_are_static_strings() {
        for code in 0..10 {
            // SAFETY: vtex_status_name returns static NUL-terminated strings.
            let name = unsafe { CStr::from_ptr(vtex_status_name(code)) };
            assert_eq!(
                name.to_str().unwrap(),
                Status::from_code(code).unwrap().name()
            );
        }
        // SAFETY: as above.
        let unknown = unsafe { CStr::from_ptr(vtex_status_name(-1)) };
        assert_eq!(unknown.to_str().unwrap(), "unknown status");
    }
}
