//! Failures at the C boundary: the one boundary every export goes through,
//! the thread's last failure and its text (`oramg_error_message`), and the
//! generic text of each status (`oramg_status_str`).
//!
//! Nothing here allocates: a failure's text lives in fixed storage
//! ([`Text`]), and the per-thread slots hold plain values with constant
//! initialisers, so an error path in the acquisition loop does not touch
//! the heap either.

use std::cell::Cell;
use std::ffi::{c_char, CStr};
use std::fmt::{self, Write as _};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU32, Ordering};

use crate::bindings::*;

/// Bytes of a failure's text, its terminating NUL not included.
const TEXT_BYTES: usize = ORAMG_MESSAGE_BYTES as usize - 1;

/// A failure's text in fixed storage, cut at a character boundary when it
/// is longer than [`TEXT_BYTES`].
#[derive(Clone, Copy)]
pub(crate) struct Text {
    len: usize,
    bytes: [u8; TEXT_BYTES],
}

impl Text {
    const EMPTY: Text = Text {
        len: 0,
        bytes: [0; TEXT_BYTES],
    };

    fn as_str(&self) -> &str {
        // Only whole characters are ever written (see `write_str`).
        std::str::from_utf8(&self.bytes[..self.len]).unwrap_or("")
    }
}

impl fmt::Write for Text {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let room = TEXT_BYTES - self.len;
        let mut n = s.len().min(room);
        while !s.is_char_boundary(n) {
            n -= 1;
        }
        self.bytes[self.len..self.len + n].copy_from_slice(&s.as_bytes()[..n]);
        self.len += n;
        // Truncation is not an error: the text is a diagnostic.
        Ok(())
    }
}

/// Why a call failed: its status, what exactly was wrong, and for a buffer
/// too small the size it needs (for `oramg_needed_size`).
pub(crate) struct Fail {
    pub(crate) status: oramg_status,
    text: Text,
    needed: Option<usize>,
}

impl Fail {
    /// A failure with `status`, described by `what`.
    pub(crate) fn new(status: oramg_status, what: fmt::Arguments<'_>) -> Fail {
        let mut text = Text::EMPTY;
        let _ = text.write_fmt(what);
        Fail {
            status,
            text,
            needed: None,
        }
    }

    /// `ORAMG_E_BUFFER_TOO_SMALL`: `needed` bytes, vertices or triangles.
    pub(crate) fn too_small(needed: usize, what: fmt::Arguments<'_>) -> Fail {
        Fail {
            needed: Some(needed),
            ..Fail::new(ORAMG_E_BUFFER_TOO_SMALL, what)
        }
    }

    /// The failure's text (without the function name the boundary adds).
    #[cfg(test)]
    pub(crate) fn text(&self) -> &str {
        self.text.as_str()
    }
}

/// `fail!(STATUS, "format", args…)`: a [`Fail`] with a formatted text.
macro_rules! fail {
    ($status:expr, $($arg:tt)+) => {
        $crate::error::Fail::new($status, format_args!($($arg)+))
    };
}
pub(crate) use fail;

/// What a call did.
pub(crate) type Outcome = Result<(), Fail>;

thread_local! {
    /// What the last ORAMG_E_BUFFER_TOO_SMALL asked for.
    static NEEDED: Cell<usize> = const { Cell::new(0) };
    /// The status of the last call that returned one (through `boundary`).
    static LAST_STATUS: Cell<oramg_status> = const { Cell::new(ORAMG_OK) };
    /// The text of the last failure, function name first.
    static LAST_TEXT: Cell<Text> = const { Cell::new(Text::EMPTY) };
}

thread_local! {
    /// How many boundary calls this thread is inside (a callback may
    /// re-enter the API).
    static INSIDE: Cell<u32> = const { Cell::new(0) };
    /// Panics inside the boundary whose report the hook kept off stderr.
    static SILENCED: Cell<u64> = const { Cell::new(0) };
}

/// Keeps the report of a panic inside the boundary off the host program's
/// stderr (its message reaches the caller through `oramg_error_message`);
/// every other panic goes to the hook that was installed before. Installed
/// once per process, on the first call through the boundary (one
/// allocation, for the hook itself).
fn silence_panics_inside_the_boundary() {
    static INSTALL: std::sync::Once = std::sync::Once::new();
    INSTALL.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let inside = INSIDE.try_with(Cell::get).unwrap_or(0) > 0;
            if inside {
                let _ = SILENCED.try_with(|n| n.set(n.get() + 1));
            } else {
                previous(info);
            }
        }));
    });
}

/// Runs `f`, stopping any panic here (it becomes `ORAMG_E_PANIC` with the
/// panic's message, and prints nothing).
fn guarded(f: impl FnOnce() -> Outcome) -> Outcome {
    silence_panics_inside_the_boundary();
    let _ = INSIDE.try_with(|n| n.set(n.get() + 1));
    let result = catch_unwind(AssertUnwindSafe(f));
    let _ = INSIDE.try_with(|n| n.set(n.get().saturating_sub(1)));
    match result {
        Ok(outcome) => outcome,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .copied()
                .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
                .unwrap_or("(no message)");
            Err(fail!(
                ORAMG_E_PANIC,
                "internal panic: {what} (a bug: please report it)"
            ))
        }
    }
}

/// What [`DECLARED_ABI`] holds before `oramg_init`.
const ABI_UNDECLARED: u32 = 0;
/// What [`DECLARED_ABI`] holds once a program declared another ABI.
const ABI_MISMATCHED: u32 = u32::MAX;

/// The ABI the program declared with `oramg_init`: [`ABI_UNDECLARED`]
/// until then, the library's own once declared, [`ABI_MISMATCHED`] for
/// ever once another was (a part of the program was compiled against
/// another header, so no later declaration makes its structs safe).
static DECLARED_ABI: AtomicU32 = AtomicU32::new(ABI_UNDECLARED);
/// The first other ABI a program declared, for the refusals' text.
static FOREIGN_ABI: AtomicU32 = AtomicU32::new(0);

/// `oramg_init`: the program declares the ABI it was compiled for.
fn declare_abi(abi_version: u32) -> Outcome {
    if abi_version == ORAMG_ABI_VERSION {
        // The library's own ABI: declared, unless another was before.
        let _ = DECLARED_ABI.compare_exchange(
            ABI_UNDECLARED,
            ORAMG_ABI_VERSION,
            Ordering::AcqRel,
            Ordering::Acquire,
        );
        return abi_declared();
    }
    let _ = FOREIGN_ABI.compare_exchange(0, abi_version, Ordering::AcqRel, Ordering::Acquire);
    DECLARED_ABI.store(ABI_MISMATCHED, Ordering::Release);
    Err(fail!(
        ORAMG_E_ABI,
        "the program was compiled for ABI {abi_version}, this library is ABI {ORAMG_ABI_VERSION}: \
         the structs' layouts differ; every call is refused from now on"
    ))
}

/// Whether the program declared this library's ABI (see `oramg_init`).
fn abi_declared() -> Outcome {
    match DECLARED_ABI.load(Ordering::Acquire) {
        ORAMG_ABI_VERSION => Ok(()),
        ABI_UNDECLARED => Err(fail!(
            ORAMG_E_ABI,
            "oramg_init(ORAMG_ABI_VERSION) was not called: this library (ABI \
             {ORAMG_ABI_VERSION}) cannot tell whether the program's structs have its layout \
             (a program of an earlier ABI never calls it)"
        )),
        _ => Err(fail!(
            ORAMG_E_ABI,
            "a part of this program declared ABI {} to oramg_init, this library is ABI \
             {ORAMG_ABI_VERSION}: every call is refused",
            FOREIGN_ABI.load(Ordering::Acquire)
        )),
    }
}

/// See `oramg.h`.
#[no_mangle]
pub extern "C" fn oramg_init(abi_version: u32) -> oramg_status {
    record("oramg_init", guarded(|| declare_abi(abi_version)))
}

/// The one boundary every export that returns a status goes through:
/// refuses the call until the program declared this library's ABI
/// (`oramg_init`), runs `f`, stops any panic, records the outcome as this
/// thread's last call of `function` (for `oramg_error_message` and
/// `oramg_needed_size`) and returns its status.
pub(crate) fn boundary(function: &'static str, f: impl FnOnce() -> Outcome) -> oramg_status {
    record(
        function,
        guarded(|| {
            abi_declared()?;
            f()
        }),
    )
}

/// Records `outcome` as this thread's last call of `function` and returns
/// its status.
fn record(function: &'static str, outcome: Outcome) -> oramg_status {
    match outcome {
        Ok(()) => {
            // Gone only while the thread is torn down: nothing to record.
            let _ = LAST_STATUS.try_with(|s| s.set(ORAMG_OK));
            ORAMG_OK
        }
        Err(e) => {
            // Truthful after every failing call: a too-small buffer always
            // records what it needs (0 if unknown, never a stale size).
            if e.status == ORAMG_E_BUFFER_TOO_SMALL || e.needed.is_some() {
                let _ = NEEDED.try_with(|c| c.set(e.needed.unwrap_or(0)));
            }
            let mut text = Text::EMPTY;
            let _ = write!(text, "{function}: {}", e.text.as_str());
            let _ = LAST_TEXT.try_with(|t| t.set(text));
            let _ = LAST_STATUS.try_with(|s| s.set(e.status));
            e.status
        }
    }
}

/// As [`boundary`] for an export that returns nothing: stops any panic and
/// leaves the thread's last failure as it was.
pub(crate) fn quiet(f: impl FnOnce() -> Outcome) {
    let _ = guarded(f);
}

/// The generic text of a status.
fn generic(s: oramg_status) -> Option<&'static CStr> {
    Some(match s {
        ORAMG_OK => c"ok",
        ORAMG_E_NULL => c"a required pointer is NULL",
        ORAMG_E_BUFFER_TOO_SMALL => c"buffer too small (see oramg_needed_size)",
        ORAMG_E_INVALID_RIG => c"invalid rig description",
        ORAMG_E_MISALIGNED => c"memory not aligned as required",
        ORAMG_E_BAD_PACKET => c"lidar packet has the wrong length",
        ORAMG_E_BAD_RANGE => c"range exceeds the 20-bit field",
        ORAMG_E_BAD_ARGUMENT => c"argument out of range",
        ORAMG_E_STATE => c"object not in the state this call needs",
        ORAMG_E_FINE_MESH => c"fine mesh could not be built for this rig",
        ORAMG_E_GPU_UNAVAILABLE => c"built without the CUDA backend",
        ORAMG_E_GPU => c"a CUDA call failed (see oramg_error_message)",
        ORAMG_E_RESERVED => c"a reserved field is not 0",
        ORAMG_E_ABI => c"oramg_init(ORAMG_ABI_VERSION) not called, or another ABI declared",
        ORAMG_E_PANIC => c"internal panic (a bug; please report)",
        _ => return None,
    })
}

/// See `oramg.h`.
#[no_mangle]
pub extern "C" fn oramg_status_str(s: oramg_status) -> *const c_char {
    generic(s).unwrap_or(c"unknown status").as_ptr()
}

/// See `oramg.h`.
#[no_mangle]
pub extern "C" fn oramg_needed_size() -> usize {
    // 0 while the thread is being torn down (its slot is gone).
    NEEDED.try_with(Cell::get).unwrap_or(0)
}

/// The text `oramg_error_message` gives for `status` on this thread.
fn message_of(status: oramg_status) -> Text {
    let last = LAST_STATUS.try_with(Cell::get).unwrap_or(ORAMG_OK);
    if status != ORAMG_OK && status == last {
        if let Ok(text) = LAST_TEXT.try_with(Cell::get) {
            return text;
        }
    }
    let mut text = Text::EMPTY;
    let _ = match generic(status) {
        Some(g) => text.write_str(g.to_str().unwrap_or("")),
        None => write!(text, "unknown status {status}"),
    };
    text
}

/// # Safety
/// See `oramg.h`: `buf` is null or writable for `len` bytes; `written` is
/// null or writable.
#[no_mangle]
pub unsafe extern "C" fn oramg_error_message(
    status: oramg_status,
    buf: *mut c_char,
    len: usize,
    written: *mut usize,
) -> oramg_status {
    let outcome = guarded(|| {
        if buf.is_null() && len > 0 {
            return Err(fail!(ORAMG_E_NULL, "buf is NULL"));
        }
        let text = message_of(status);
        let full = text.as_str();
        if !written.is_null() {
            // SAFETY: non-null and writable per the contract; no alignment
            // is assumed.
            unsafe { written.write_unaligned(full.len()) };
        }
        if len == 0 {
            return Err(fail!(ORAMG_E_BUFFER_TOO_SMALL, "len is 0"));
        }
        let mut n = full.len().min(len - 1);
        while !full.is_char_boundary(n) {
            n -= 1;
        }
        // SAFETY: `buf` is non-null and `len > n` bytes long per the
        // contract; the text is our own storage, so they do not overlap.
        unsafe {
            std::ptr::copy_nonoverlapping(full.as_ptr(), buf.cast::<u8>(), n);
            buf.add(n).write(0);
        }
        if n < full.len() {
            return Err(fail!(ORAMG_E_BUFFER_TOO_SMALL, "truncated"));
        }
        Ok(())
    });
    // Not recorded: asking for a message must not replace the failure it
    // describes.
    match outcome {
        Ok(()) => ORAMG_OK,
        Err(e) => e.status,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texts_are_cut_at_character_boundaries() {
        let mut t = Text::EMPTY;
        for _ in 0..200 {
            let _ = t.write_str("é");
        }
        assert_eq!(t.as_str().len(), TEXT_BYTES - 1);
        assert!(t.as_str().chars().all(|c| c == 'é'));
    }

    #[test]
    fn a_panic_becomes_a_status_with_its_message() {
        assert_eq!(oramg_init(ORAMG_ABI_VERSION), ORAMG_OK);
        let silenced = SILENCED.with(Cell::get);
        let s = boundary("test_call", || panic!("boom {}", 7));
        assert_eq!(s, ORAMG_E_PANIC);
        // The hook saw it and kept it off stderr; outside the boundary the
        // thread is no longer marked.
        assert_eq!(SILENCED.with(Cell::get), silenced + 1);
        assert_eq!(INSIDE.with(Cell::get), 0);
        let text = message_of(ORAMG_E_PANIC);
        assert_eq!(
            text.as_str(),
            "test_call: internal panic: boom 7 (a bug: please report it)"
        );
        // Another status gets the generic text; a success clears the record.
        assert_eq!(
            message_of(ORAMG_E_NULL).as_str(),
            "a required pointer is NULL"
        );
        assert_eq!(boundary("test_call", || Ok(())), ORAMG_OK);
        assert_eq!(
            message_of(ORAMG_E_PANIC).as_str(),
            "internal panic (a bug; please report)"
        );
        assert_eq!(message_of(4242).as_str(), "unknown status 4242");
    }
}
