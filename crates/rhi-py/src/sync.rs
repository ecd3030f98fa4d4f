//! One Rust value shared by the Python threads that hold its object.
//!
//! A pyclass's own borrow flag cannot be used: a call that releases the GIL (`py.detach`)
//! keeps its borrow, and a `&mut self` call from another thread then fails with pyo3's
//! `PanicException` (a `BaseException`). Every wrapped value lives instead in a
//! [`Shared`], an `RwLock` inside a `frozen` pyclass, and every method takes `&self`:
//!
//! - [`Shared::read`] waits for a writer (readers run in parallel);
//! - [`Shared::write_wait`] waits for the readers and the writer;
//! - [`Shared::try_write`] raises `rhi.BusyError` when any other call holds the value.
//!
//! No deadlock: a thread never waits for the lock while it holds the GIL (it waits inside
//! `py.detach`), so the thread holding the lock can always take the GIL back and finish.

use std::sync::{Mutex, RwLock, TryLockError};

use pyo3::prelude::*;

use crate::errors::{self, Kind, RhiResult};

/// A value behind an `RwLock`, with the name of its Python class for the messages.
pub struct Shared<T> {
    class: &'static str,
    value: RwLock<T>,
    /// The method holding the write lock, for the message of `BusyError`.
    writer: Mutex<Option<&'static str>>,
}

fn poisoned(class: &str, method: &str) -> errors::RhiErr {
    errors::error(
        Kind::Simulation,
        format!(
            "{class}.{method}: an earlier call on this {class} failed with an internal error \
             while changing it, so its state may be inconsistent; create a new {class}"
        ),
    )
    .into()
}

impl<T: Send + Sync> Shared<T> {
    /// Wraps `value` of the Python class `class`.
    pub fn new(class: &'static str, value: T) -> Self {
        Self {
            class,
            value: RwLock::new(value),
            writer: Mutex::new(None),
        }
    }

    /// Runs `f` on the value, waiting (with the GIL released) while another thread
    /// changes it. `f` must not need the GIL: it copies out what the caller converts.
    pub fn read<R: Send>(
        &self,
        py: Python<'_>,
        method: &str,
        f: impl FnOnce(&T) -> R + Send,
    ) -> RhiResult<R> {
        match self.value.try_read() {
            Ok(guard) => Ok(f(&guard)),
            Err(TryLockError::WouldBlock) => py.detach(|| match self.value.read() {
                Ok(guard) => Ok(f(&guard)),
                Err(_) => Err(poisoned(self.class, method)),
            }),
            Err(TryLockError::Poisoned(_)) => Err(poisoned(self.class, method)),
        }
    }

    /// Runs `f` on the value with the GIL released, in parallel with other readers
    /// (waiting for a writer first): for long computations that only read.
    pub fn read_detached<R: Send>(
        &self,
        py: Python<'_>,
        method: &str,
        f: impl FnOnce(&T) -> R + Send,
    ) -> RhiResult<R> {
        py.detach(|| match self.value.read() {
            Ok(guard) => Ok(f(&guard)),
            Err(_) => Err(poisoned(self.class, method)),
        })
    }

    /// Runs `f` on the value alone, waiting (with the GIL released) for every other call.
    pub fn write_wait<R: Send>(
        &self,
        py: Python<'_>,
        method: &'static str,
        f: impl FnOnce(&mut T) -> R + Send,
    ) -> RhiResult<R> {
        match self.value.try_write() {
            Ok(mut guard) => Ok(f(&mut guard)),
            Err(TryLockError::WouldBlock) => py.detach(|| match self.value.write() {
                Ok(mut guard) => Ok(f(&mut guard)),
                Err(_) => Err(poisoned(self.class, method)),
            }),
            Err(TryLockError::Poisoned(_)) => Err(poisoned(self.class, method)),
        }
    }

    /// Runs `f` on the value alone, or raises `rhi.BusyError` naming `class.method` when
    /// another call on it is running in another thread. `f` runs with the GIL held and may
    /// release it (`py.detach`) for a long computation; the value stays locked until `f`
    /// returns.
    pub fn try_write<R>(
        &self,
        method: &'static str,
        f: impl FnOnce(&mut T) -> RhiResult<R>,
    ) -> RhiResult<R> {
        match self.value.try_write() {
            Ok(mut guard) => {
                self.set_writer(Some(method));
                let out = f(&mut guard);
                self.set_writer(None);
                out
            }
            Err(TryLockError::WouldBlock) => {
                let by = match self.writer.lock().ok().and_then(|w| *w) {
                    Some(m) => format!("{}.{m} is running", self.class),
                    None => "another call is reading it".to_owned(),
                };
                Err(errors::error(
                    Kind::Busy,
                    format!(
                        "{class}.{method}: the {class} is in use by another thread ({by}); \
                         wait for that call to return, or give each thread its own {class}",
                        class = self.class
                    ),
                )
                .into())
            }
            Err(TryLockError::Poisoned(_)) => Err(poisoned(self.class, method)),
        }
    }

    fn set_writer(&self, method: Option<&'static str>) {
        if let Ok(mut w) = self.writer.lock() {
            *w = method;
        }
    }

    /// The value if no other call holds it, without waiting (for `__repr__`).
    pub fn peek<R>(&self, f: impl FnOnce(&T) -> R) -> Option<R> {
        self.value.try_read().ok().map(|guard| f(&guard))
    }
}
