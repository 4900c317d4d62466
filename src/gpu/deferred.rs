//! Deferred destruction. Every owner of a Vulkan object hands it here when it is dropped,
//! tagged with the serial of the next frame to begin; it is destroyed once no frame begun
//! before that (and so possibly recording or running with it) is still in flight. So when
//! the GPU is done with an object is a property of the type, not a convention: dropping a
//! renderer while its frames run queues its objects behind their fences.
//!
//! Serials are device-wide, so several frame rings on one device (a bench that renders a
//! reference beside the tested renderer) are covered alike. One-shot submissions wait for
//! their own fence before returning, so they need no serial.

use std::collections::BTreeSet;
use std::sync::Mutex;

use gpu_allocator::vulkan::Allocation;

/// A raw handle and the function that destroys it.
pub(crate) struct RawObject {
    pub raw: u64,
    pub destroy: unsafe fn(&ash::Device, u64),
}

/// What one owner leaves behind: handles, destroyed in order, then its memory.
#[derive(Default)]
pub(crate) struct Garbage {
    pub objects: Vec<RawObject>,
    pub allocation: Option<Allocation>,
}

#[derive(Default)]
struct Timeline {
    /// Serial the next frame will get.
    next: u64,
    /// Frames begun and not yet retired (their fence not yet seen signalled).
    in_flight: BTreeSet<u64>,
    /// (tag, garbage): frames with a serial below the tag may still use it.
    pending: Vec<(u64, Garbage)>,
}

impl Timeline {
    fn done_below(&self, tag: u64) -> bool {
        self.in_flight.first().is_none_or(|&oldest| oldest >= tag)
    }
}

#[derive(Default)]
pub(crate) struct DeferredQueue {
    inner: Mutex<Timeline>,
}

impl DeferredQueue {
    fn lock(&self) -> std::sync::MutexGuard<'_, Timeline> {
        // A panic while holding the lock leaves the timeline consistent (every update is a
        // single insert/remove), so a poisoned lock is still usable.
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A new frame begins: its serial.
    pub fn begin_frame(&self) -> u64 {
        let mut t = self.lock();
        let serial = t.next;
        t.next += 1;
        t.in_flight.insert(serial);
        serial
    }

    /// Frame `serial` retired (its fence signalled, or it was never submitted): the garbage
    /// that no frame in flight can use any more.
    pub fn end_frame(&self, serial: u64) -> Vec<Garbage> {
        let mut t = self.lock();
        t.in_flight.remove(&serial);
        let pending = std::mem::take(&mut t.pending);
        let (ready, keep): (Vec<_>, Vec<_>) =
            pending.into_iter().partition(|(tag, _)| t.done_below(*tag));
        t.pending = keep;
        ready.into_iter().map(|(_, g)| g).collect()
    }

    /// Queues `garbage`, or gives it back when nothing in flight can use it.
    pub fn push(&self, garbage: Garbage) -> Option<Garbage> {
        let mut t = self.lock();
        let tag = t.next;
        if t.done_below(tag) {
            return Some(garbage);
        }
        t.pending.push((tag, garbage));
        None
    }

    /// Everything still queued (device teardown, after the device went idle).
    pub fn drain(&self) -> Vec<Garbage> {
        let mut t = self.lock();
        t.in_flight.clear();
        std::mem::take(&mut t.pending)
            .into_iter()
            .map(|(_, g)| g)
            .collect()
    }

    pub fn pending(&self) -> usize {
        self.lock().pending.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g() -> Garbage {
        Garbage::default()
    }

    #[test]
    fn garbage_waits_for_every_frame_begun_before_it() {
        let q = DeferredQueue::default();
        assert!(q.push(g()).is_some(), "nothing in flight: destroy at once");
        let f0 = q.begin_frame();
        let f1 = q.begin_frame();
        assert!(q.push(g()).is_none());
        let f2 = q.begin_frame();
        // Frame 1 retiring first is not enough: frame 0 may still use the object.
        assert!(q.end_frame(f1).is_empty());
        assert_eq!(q.end_frame(f0).len(), 1, "frames 0 and 1 done");
        assert!(q.push(g()).is_none(), "frame 2 still in flight");
        assert_eq!(q.end_frame(f2).len(), 1);
        assert_eq!(q.pending(), 0);
    }
}
