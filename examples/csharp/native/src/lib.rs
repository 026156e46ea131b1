//! kinescore_native: the few Zenoh calls a kinescore game client needs — open a session, subscribe
//! to key expressions, receive, ask a query, put a value, close — behind a plain C ABI, so that C#
//! reaches Zenoh through P/Invoke (Unity, Godot .NET, Mono, .NET) without a Zenoh package on NuGet.
//!
//! Handles are opaque pointers; every call returns 0 (or a count) on success and -1 on failure, with
//! the reason in `ksn_last_error` (per thread). Received values are never pushed into the caller from
//! Zenoh's threads: every subscriber of a session files them, in arrival order, in the session's one
//! queue, and the caller takes them out with `ksn_drain` on a thread of its own (a game's main thread
//! once per frame, or a thread it started). Foreign threads calling into a managed runtime is what
//! breaks there: Mono waits for such threads at exit, IL2CPP needs each of them attached. Callbacks
//! run on the calling thread, during the call, and get the key and the payload as (pointer, length)
//! pairs valid only during that call. include/kinescore_native.h declares the same functions.
//!
//! Safety, for every `unsafe extern "C"` function: handles are those this library returned and not yet
//! closed, strings are NUL-terminated, (pointer, length) pairs and out pointers are valid — the C
//! header's contract, which Rust cannot check.
#![allow(clippy::missing_safety_doc)] // the contract above holds for all of them

use std::cell::RefCell;
use std::ffi::{c_char, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use zenoh::bytes::Encoding;
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// Bumped whenever a signature below changes; the C# side checks it when it loads the library.
pub const KSN_ABI_VERSION: u32 = 1;

/// Values a session's queue holds before it drops new ones (counted by `ksn_dropped`): a caller that
/// stops draining must not stall Zenoh's link to the service, nor fill the memory.
pub const KSN_QUEUE_CAPACITY: usize = 65536;

/// `context, tag, key, key_len, payload, payload_len` of one received value; `tag` is the one its
/// subscriber was declared with.
pub type KsnValueCallback = extern "C" fn(
    context: *mut c_void,
    tag: u64,
    key: *const u8,
    key_len: usize,
    payload: *const u8,
    payload_len: usize,
);

/// `context, ok, key, key_len, payload, payload_len` of one reply to a get: `ok` is 1 for a reply,
/// 0 for an error reply (whose key is empty and whose payload is the error's).
pub type KsnReplyCallback = extern "C" fn(
    context: *mut c_void,
    ok: i32,
    key: *const u8,
    key_len: usize,
    payload: *const u8,
    payload_len: usize,
);

struct Received {
    tag: u64,
    key: String,
    payload: Vec<u8>,
}

pub struct KsnSession {
    session: zenoh::Session,
    sender: SyncSender<Received>,
    queue: Mutex<Receiver<Received>>,
    dropped: Arc<AtomicU64>,
}

pub struct KsnSubscriber(zenoh::pubsub::Subscriber<()>);

thread_local! {
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Runs `body`, turning an error or a panic into -1 and the thread's last error.
fn guarded(body: impl FnOnce() -> Result<i32, String>) -> i32 {
    let message = match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(value)) => return value,
        Ok(Err(message)) => message,
        Err(_) => {
            "kinescore_native: internal error (a panic in Zenoh or in this library)".to_string()
        }
    };
    LAST_ERROR.with(|last| *last.borrow_mut() = message);
    -1
}

unsafe fn text<'a>(ptr: *const c_char, what: &str) -> Result<&'a str, String> {
    if ptr.is_null() {
        return Err(format!("{what} is null"));
    }
    CStr::from_ptr(ptr)
        .to_str()
        .map_err(|e| format!("{what} is not UTF-8: {e}"))
}

unsafe fn bytes<'a>(ptr: *const u8, len: usize) -> &'a [u8] {
    if ptr.is_null() || len == 0 {
        &[]
    } else {
        std::slice::from_raw_parts(ptr, len)
    }
}

unsafe fn session<'a>(handle: *const KsnSession) -> Result<&'a KsnSession, String> {
    handle
        .as_ref()
        .ok_or_else(|| "the session handle is null (closed?)".to_string())
}

#[no_mangle]
pub extern "C" fn ksn_abi_version() -> u32 {
    KSN_ABI_VERSION
}

/// Copies the calling thread's last error, NUL-terminated and cut to `capacity`, into `buffer`;
/// returns its full length in bytes (0: no error).
#[no_mangle]
pub unsafe extern "C" fn ksn_last_error(buffer: *mut u8, capacity: usize) -> usize {
    LAST_ERROR.with(|last| {
        let last = last.borrow();
        if !buffer.is_null() && capacity > 0 {
            let n = last.len().min(capacity - 1);
            std::ptr::copy_nonoverlapping(last.as_ptr(), buffer, n);
            *buffer.add(n) = 0;
        }
        last.len()
    })
}

/// Opens a Zenoh session from a JSON5 configuration (Zenoh's own format, e.g.
/// `{mode: "client", connect: {endpoints: ["tcp/127.0.0.1:7447"]}}`) into `*out`.
#[no_mangle]
pub unsafe extern "C" fn ksn_open(config_json5: *const c_char, out: *mut *mut KsnSession) -> i32 {
    guarded(|| {
        if out.is_null() {
            return Err("ksn_open: out is null".into());
        }
        let config = zenoh::Config::from_json5(text(config_json5, "the configuration")?)
            .map_err(|e| format!("bad Zenoh configuration: {e}"))?;
        let opened = zenoh::open(config)
            .wait()
            .map_err(|e| format!("cannot open a Zenoh session: {e}"))?;
        let (sender, queue) = sync_channel(KSN_QUEUE_CAPACITY);
        *out = Box::into_raw(Box::new(KsnSession {
            session: opened,
            sender,
            queue: Mutex::new(queue),
            dropped: Arc::new(AtomicU64::new(0)),
        }));
        Ok(0)
    })
}

/// Closes the session (its subscribers stop) and frees the handle. Null is accepted and ignored. No
/// other call on this session may be running or start (a thread in `ksn_drain`: stop it first).
#[no_mangle]
pub unsafe extern "C" fn ksn_close(handle: *mut KsnSession) -> i32 {
    guarded(|| {
        if handle.is_null() {
            return Ok(0);
        }
        let owned = Box::from_raw(handle);
        owned
            .session
            .close()
            .wait()
            .map_err(|e| format!("closing the Zenoh session: {e}"))?;
        Ok(0)
    })
}

/// Declares a subscriber on `key_expr` (wildcards allowed: `kinescore/session/*/rep`) filing every
/// value put there, with `tag`, in the session's queue, into `*out`. Deletions are not filed.
#[no_mangle]
pub unsafe extern "C" fn ksn_subscribe(
    handle: *const KsnSession,
    key_expr: *const c_char,
    tag: u64,
    out: *mut *mut KsnSubscriber,
) -> i32 {
    guarded(|| {
        if out.is_null() {
            return Err("ksn_subscribe: out is null".into());
        }
        let key_expr = text(key_expr, "the key expression")?;
        let owner = session(handle)?;
        let (sender, dropped) = (owner.sender.clone(), owner.dropped.clone());
        let subscriber = owner
            .session
            .declare_subscriber(key_expr)
            .callback(move |sample| {
                if sample.kind() != SampleKind::Put {
                    return;
                }
                let received = Received {
                    tag,
                    key: sample.key_expr().as_str().to_owned(),
                    payload: sample.payload().to_bytes().into_owned(),
                };
                if let Err(TrySendError::Full(_)) = sender.try_send(received) {
                    dropped.fetch_add(1, Ordering::Relaxed);
                }
            })
            .wait()
            .map_err(|e| format!("cannot subscribe to {key_expr:?}: {e}"))?;
        *out = Box::into_raw(Box::new(KsnSubscriber(subscriber)));
        Ok(0)
    })
}

/// Takes values out of the session's queue, oldest first, calling `callback` on this thread for each:
/// waits up to `timeout_ms` (0: not at all) for the first, then takes those already there, up to
/// `max_values`. Returns how many it took. One thread at a time; the callback must not call it again.
#[no_mangle]
pub unsafe extern "C" fn ksn_drain(
    handle: *const KsnSession,
    timeout_ms: u64,
    max_values: u32,
    callback: KsnValueCallback,
    context: *mut c_void,
) -> i32 {
    guarded(|| {
        let queue = session(handle)?
            .queue
            .lock()
            .map_err(|_| "the queue's lock is poisoned".to_string())?;
        let mut next = if timeout_ms == 0 {
            queue.try_recv().ok()
        } else {
            queue.recv_timeout(Duration::from_millis(timeout_ms)).ok()
        };
        let mut count = 0;
        while let Some(value) = next {
            callback(
                context,
                value.tag,
                value.key.as_ptr(),
                value.key.len(),
                value.payload.as_ptr(),
                value.payload.len(),
            );
            count += 1;
            if count >= max_values.min(i32::MAX as u32) as i32 {
                break;
            }
            next = queue.try_recv().ok();
        }
        Ok(count)
    })
}

/// How many values the session's queue has dropped because it was full (not drained).
#[no_mangle]
pub unsafe extern "C" fn ksn_dropped(handle: *const KsnSession) -> u64 {
    handle
        .as_ref()
        .map_or(0, |s| s.dropped.load(Ordering::Relaxed))
}

/// Undeclares the subscriber and frees the handle. Values it filed before may still be in the queue
/// (and one may still be filed while this runs): skip the tags you no longer know.
#[no_mangle]
pub unsafe extern "C" fn ksn_unsubscribe(handle: *mut KsnSubscriber) -> i32 {
    guarded(|| {
        if handle.is_null() {
            return Ok(0);
        }
        let owned = Box::from_raw(handle);
        owned
            .0
            .undeclare()
            .wait()
            .map_err(|e| format!("undeclaring the subscriber: {e}"))?;
        Ok(0)
    })
}

/// Puts `payload` (JSON, encoding application/json) on `key`.
#[no_mangle]
pub unsafe extern "C" fn ksn_put(
    handle: *const KsnSession,
    key: *const c_char,
    payload: *const u8,
    payload_len: usize,
) -> i32 {
    guarded(|| {
        let key = text(key, "the key")?;
        session(handle)?
            .session
            .put(key, bytes(payload, payload_len).to_vec())
            .encoding(Encoding::APPLICATION_JSON)
            .wait()
            .map_err(|e| format!("cannot put on {key:?}: {e}"))?;
        Ok(0)
    })
}

/// Sends a query on `selector` with an optional JSON payload (null or length 0: none) and waits up to
/// `timeout_ms` for its replies, calling `callback` on this thread for each one as it comes.
/// Returns the number of replies (0: nobody answered).
#[no_mangle]
pub unsafe extern "C" fn ksn_get(
    handle: *const KsnSession,
    selector: *const c_char,
    payload: *const u8,
    payload_len: usize,
    timeout_ms: u64,
    callback: KsnReplyCallback,
    context: *mut c_void,
) -> i32 {
    guarded(|| {
        let selector = text(selector, "the selector")?;
        let body = bytes(payload, payload_len);
        let mut query = session(handle)?
            .session
            .get(selector)
            .timeout(Duration::from_millis(timeout_ms));
        if !body.is_empty() {
            query = query
                .payload(body.to_vec())
                .encoding(Encoding::APPLICATION_JSON);
        }
        let replies = query
            .wait()
            .map_err(|e| format!("cannot query {selector:?}: {e}"))?;
        let mut count = 0;
        while let Ok(reply) = replies.recv() {
            match reply.result() {
                Ok(sample) => {
                    let key = sample.key_expr().as_str();
                    let payload = sample.payload().to_bytes();
                    callback(
                        context,
                        1,
                        key.as_ptr(),
                        key.len(),
                        payload.as_ptr(),
                        payload.len(),
                    );
                }
                Err(error) => {
                    let payload = error.payload().to_bytes();
                    callback(
                        context,
                        0,
                        std::ptr::null(),
                        0,
                        payload.as_ptr(),
                        payload.len(),
                    );
                }
            }
            count += 1;
        }
        Ok(count)
    })
}
