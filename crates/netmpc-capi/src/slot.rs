//! Static storage without a heap and without data races: a value in a `static`, behind
//! an atomic state (empty, ready, in use). A call that finds it in use gets
//! [`Status::Busy`] instead of a second reference, so no two `&mut` ever coexist (an
//! interrupt calling the API during a step, or a second thread).
use crate::status::Status;
use core::cell::UnsafeCell;
use core::mem::MaybeUninit;
use core::sync::atomic::{AtomicU8, Ordering};

const EMPTY: u8 = 0;
const READY: u8 = 1;
const BUSY: u8 = 2;

pub struct Slot<T> {
    state: AtomicU8,
    value: UnsafeCell<MaybeUninit<T>>,
}

// SAFETY: the value is reached only through `Guard`, and the state machine hands out at
// most one guard at a time (compare-exchange to BUSY), so access is exclusive.
unsafe impl<T: Send> Sync for Slot<T> {}

/// Exclusive access to a ready slot; releases it on drop.
pub struct Guard<'a, T> {
    slot: &'a Slot<T>,
    release_to: u8,
}

impl<T> Slot<T> {
    /// An empty slot (zero-initialised storage: it lands in `.bss`).
    pub const fn new() -> Self {
        Slot {
            state: AtomicU8::new(EMPTY),
            value: UnsafeCell::new(MaybeUninit::uninit()),
        }
    }

    /// Exclusive access to the value: [`Status::NotInitialised`] if empty,
    /// [`Status::Busy`] if in use.
    pub fn lock(&self) -> Result<Guard<'_, T>, Status> {
        match self
            .state
            .compare_exchange(READY, BUSY, Ordering::Acquire, Ordering::Relaxed)
        {
            Ok(_) => Ok(Guard {
                slot: self,
                release_to: READY,
            }),
            Err(BUSY) => Err(Status::Busy),
            Err(_) => Err(Status::NotInitialised),
        }
    }

    /// Replaces the value by `make()` (the slot is empty if it fails). `make` runs with
    /// the slot held, so it may lock other slots but not this one.
    pub fn init(&self, make: impl FnOnce() -> Result<T, Status>) -> Result<(), Status> {
        let prev = self.state.load(Ordering::Relaxed);
        if prev == BUSY
            || self
                .state
                .compare_exchange(prev, BUSY, Ordering::Acquire, Ordering::Relaxed)
                .is_err()
        {
            return Err(Status::Busy);
        }
        // The held slot is empty from here until the value is written.
        let mut g = Guard {
            slot: self,
            release_to: EMPTY,
        };
        let v = make()?;
        // SAFETY: the slot is held (BUSY) by `g`; the old value (if any) needs no drop
        // (the core's types own no resources) and is overwritten.
        unsafe { (*self.value.get()).write(v) };
        g.release_to = READY;
        Ok(())
    }
}

impl<T> Slot<T> {
    /// [`Slot::init`] building the value in place: `make` gets the (uninitialised)
    /// storage (no value of `T` is moved).
    ///
    /// # Safety
    /// `make` must have initialised the storage whenever it returns `Ok`.
    pub unsafe fn init_in_place(
        &self,
        make: impl FnOnce(&mut MaybeUninit<T>) -> Result<(), Status>,
    ) -> Result<(), Status> {
        let prev = self.state.load(Ordering::Relaxed);
        if prev == BUSY
            || self
                .state
                .compare_exchange(prev, BUSY, Ordering::Acquire, Ordering::Relaxed)
                .is_err()
        {
            return Err(Status::Busy);
        }
        let mut g = Guard {
            slot: self,
            release_to: EMPTY,
        };
        // SAFETY: the slot is held (BUSY) by `g`: this is the only reference. `make`
        // initialised it if it returns `Ok` (the caller's contract).
        make(unsafe { &mut *self.value.get() })?;
        g.release_to = READY;
        Ok(())
    }
}

impl<T> core::ops::Deref for Guard<'_, T> {
    type Target = T;
    fn deref(&self) -> &T {
        // SAFETY: a guard exists only for a READY slot it holds exclusively (`lock`), so
        // the value is initialised and no other reference exists.
        unsafe { (*self.slot.value.get()).assume_init_ref() }
    }
}

impl<T> core::ops::DerefMut for Guard<'_, T> {
    fn deref_mut(&mut self) -> &mut T {
        // SAFETY: as in `deref`; the guard is unique.
        unsafe { (*self.slot.value.get()).assume_init_mut() }
    }
}

impl<T> Drop for Guard<'_, T> {
    fn drop(&mut self) {
        self.slot.state.store(self.release_to, Ordering::Release);
    }
}
