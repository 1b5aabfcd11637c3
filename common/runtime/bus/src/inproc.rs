//! In-process back-end: a broker of typed queues, shared by every clone of a [`crate::Bus`].
//!
//! Also home of [`Mailbox`], the bounded blocking queue the zenoh back-end delivers into.

use crate::config::WhenFull;
use crate::error::BusError;
use std::any::Any;
use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, Weak};
use std::time::{Duration, Instant};

/// A bounded queue with blocking pop (and blocking push in [`WhenFull::Block`] mode).
#[derive(Debug)]
pub(crate) struct Mailbox<T> {
    state: Mutex<MailboxState<T>>,
    not_empty: Condvar,
    not_full: Condvar,
    depth: usize,
    when_full: WhenFull,
}

#[derive(Debug)]
struct MailboxState<T> {
    items: VecDeque<T>,
    /// The receiving side is gone: pushes are dropped, blocked pushers return.
    closed: bool,
    /// Pushers waiting for room ([`WhenFull::Block`]); observable, so a test can tell a
    /// blocked pusher from one that has not pushed yet.
    blocked: usize,
}

impl<T> Mailbox<T> {
    pub(crate) fn new(depth: usize, when_full: WhenFull) -> Self {
        Self {
            state: Mutex::new(MailboxState {
                items: VecDeque::with_capacity(depth.min(4096)),
                closed: false,
                blocked: 0,
            }),
            not_empty: Condvar::new(),
            not_full: Condvar::new(),
            depth,
            when_full,
        }
    }

    fn lock(&self) -> MutexGuard<'_, MailboxState<T>> {
        // A panic while holding this lock cannot leave the queue inconsistent (push/pop are
        // single VecDeque calls), so a poisoned lock is still usable.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Queues an item: drops the oldest or waits for room, per the mode.
    pub(crate) fn push(&self, item: T) {
        let mut st = self.lock();
        while st.items.len() >= self.depth && !st.closed {
            match self.when_full {
                WhenFull::DropOldest => {
                    st.items.pop_front();
                }
                WhenFull::Block => {
                    st.blocked += 1;
                    st = self.not_full.wait(st).unwrap_or_else(|e| e.into_inner());
                    st.blocked -= 1;
                }
            }
        }
        if st.closed {
            return;
        }
        st.items.push_back(item);
        drop(st);
        self.not_empty.notify_one();
    }

    pub(crate) fn try_pop(&self) -> Option<T> {
        let item = self.lock().items.pop_front();
        if item.is_some() && self.when_full == WhenFull::Block {
            self.not_full.notify_all();
        }
        item
    }

    /// Waits until an item arrives or the deadline passes.
    pub(crate) fn pop_until(&self, deadline: Instant) -> Option<T> {
        let mut st = self.lock();
        loop {
            if let Some(item) = st.items.pop_front() {
                drop(st);
                if self.when_full == WhenFull::Block {
                    self.not_full.notify_all();
                }
                return Some(item);
            }
            let now = Instant::now();
            if now >= deadline {
                return None;
            }
            st = self.not_empty.wait_timeout(st, deadline - now).unwrap_or_else(|e| e.into_inner()).0;
        }
    }

    /// Marks the receiver gone and wakes blocked pushers.
    pub(crate) fn close(&self) {
        let mut st = self.lock();
        st.closed = true;
        st.items.clear();
        drop(st);
        self.not_full.notify_all();
    }

    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.lock().items.len()
    }

    #[cfg(test)]
    pub(crate) fn blocked_pushers(&self) -> usize {
        self.lock().blocked
    }
}

/// One topic's subscribers.
struct Topic {
    type_name: &'static str,
    /// `Weak<Mailbox<M>>` for the topic's `M`, type-erased.
    subscribers: Vec<Box<dyn Any + Send + Sync>>,
}

/// The broker shared by clones of a bus.
#[derive(Default, Clone)]
pub(crate) struct Broker {
    topics: Arc<Mutex<HashMap<String, Topic>>>,
}

impl std::fmt::Debug for Broker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Broker").finish_non_exhaustive()
    }
}

impl Broker {
    fn lock(&self) -> MutexGuard<'_, HashMap<String, Topic>> {
        self.topics.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn check_type<M: msgs::Message>(topic: &str, t: &Topic) -> Result<(), BusError> {
        if t.type_name != M::TYPE_NAME {
            return Err(BusError::TypeMismatch {
                topic: topic.to_string(),
                existing: t.type_name,
                requested: M::TYPE_NAME,
            });
        }
        Ok(())
    }

    pub(crate) fn publisher<M: msgs::Message>(&self, topic: &str) -> Result<InProcPub<M>, BusError> {
        let mut topics = self.lock();
        let t = topics
            .entry(topic.to_string())
            .or_insert_with(|| Topic { type_name: M::TYPE_NAME, subscribers: Vec::new() });
        Self::check_type::<M>(topic, t)?;
        Ok(InProcPub { broker: self.clone(), topic: topic.to_string(), _m: std::marker::PhantomData })
    }

    pub(crate) fn subscriber<M: msgs::Message>(
        &self,
        topic: &str,
        depth: usize,
        when_full: WhenFull,
    ) -> Result<Arc<Mailbox<M>>, BusError> {
        let mut topics = self.lock();
        let t = topics
            .entry(topic.to_string())
            .or_insert_with(|| Topic { type_name: M::TYPE_NAME, subscribers: Vec::new() });
        Self::check_type::<M>(topic, t)?;
        let mb = Arc::new(Mailbox::<M>::new(depth, when_full));
        t.subscribers.push(Box::new(Arc::downgrade(&mb)));
        Ok(mb)
    }
}

/// Publisher side of an in-process topic.
pub(crate) struct InProcPub<M> {
    broker: Broker,
    topic: String,
    _m: std::marker::PhantomData<fn(M)>,
}

impl<M: msgs::Message> InProcPub<M> {
    pub(crate) fn send(&self, m: M) {
        // Collect the live mailboxes first so a blocking push never holds the broker lock.
        let live: Vec<Arc<Mailbox<M>>> = {
            let mut topics = self.broker.lock();
            let Some(t) = topics.get_mut(&self.topic) else {
                return;
            };
            t.subscribers.retain(|w| w.downcast_ref::<Weak<Mailbox<M>>>().is_some_and(|w| w.strong_count() > 0));
            t.subscribers.iter().filter_map(|w| w.downcast_ref::<Weak<Mailbox<M>>>()?.upgrade()).collect()
        };
        for mb in live {
            mb.push(m);
        }
    }

    pub(crate) fn subscriber_count(&self) -> usize {
        let topics = self.broker.lock();
        topics.get(&self.topic).map_or(0, |t| {
            t.subscribers
                .iter()
                .filter(|w| w.downcast_ref::<Weak<Mailbox<M>>>().is_some_and(|w| w.strong_count() > 0))
                .count()
        })
    }
}

/// Waits on a mailbox for at most `timeout`.
pub(crate) fn pop_timeout<T>(mb: &Mailbox<T>, timeout: Duration) -> Option<T> {
    let deadline =
        Instant::now().checked_add(timeout).unwrap_or_else(|| Instant::now() + Duration::from_secs(86_400 * 365));
    mb.pop_until(deadline)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::thread;

    #[test]
    fn drop_oldest_keeps_the_newest() {
        let mb = Mailbox::new(3, WhenFull::DropOldest);
        for i in 0..5 {
            mb.push(i);
        }
        assert_eq!(mb.len(), 3);
        assert_eq!((mb.try_pop(), mb.try_pop(), mb.try_pop(), mb.try_pop()), (Some(2), Some(3), Some(4), None));
    }

    #[test]
    fn block_waits_for_room_and_loses_nothing() {
        let mb = Arc::new(Mailbox::new(2, WhenFull::Block));
        let m2 = mb.clone();
        let h = thread::spawn(move || {
            for i in 0..100u32 {
                m2.push(i);
            }
        });
        let mut got = Vec::new();
        while got.len() < 100 {
            if let Some(v) = pop_timeout(&mb, Duration::from_secs(10)) {
                got.push(v);
            } else {
                panic!("timed out after {} items", got.len());
            }
        }
        h.join().unwrap();
        assert_eq!(got, (0..100).collect::<Vec<_>>());
    }

    #[test]
    fn close_releases_a_blocked_pusher() {
        let mb = Arc::new(Mailbox::new(1, WhenFull::Block));
        mb.push(1u8);
        let m2 = mb.clone();
        let (done_tx, done) = std::sync::mpsc::channel();
        let h = thread::spawn(move || {
            m2.push(2);
            let _ = done_tx.send(());
        });
        // Close only once the pusher is really waiting for room (else this proves nothing).
        let deadline = Instant::now() + Duration::from_secs(10);
        while mb.blocked_pushers() == 0 {
            assert!(Instant::now() < deadline, "the pusher never blocked on the full queue");
            thread::sleep(Duration::from_millis(1));
        }
        assert!(done.try_recv().is_err(), "a push into a full blocking queue returned");
        mb.close();
        done.recv_timeout(Duration::from_secs(10)).expect("close did not release the blocked pusher");
        h.join().unwrap();
        assert_eq!((mb.try_pop(), mb.blocked_pushers()), (None, 0));
    }
}
