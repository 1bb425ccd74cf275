//! The node's UDP socket and the [`Transport`] over it.
//!
//! One socket per node: it receives on the node's `--listen` address and sends every
//! datagram to one peer (the relay in front of the other node). Reading is done with
//! socket timeouts up to a deadline of the node's clock ([`UdpTransport::poll_until`]):
//! clock-sync datagrams are handed to a callback at once (the plant answers them in
//! place, so its timestamps are precise), codec datagrams go through the
//! [`PacketFilter`] into an inbox that [`Transport::recv`] empties once per sample.
use crate::clock::{is_sync, NodeClock, TimeBase};
use crate::counters::Counters;
use crate::filter::{Accepted, PacketFilter};
use netmpc_core::auth::Authenticator;
use netmpc_roles::roles::{Tick, Transport};
use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::time::Duration;

/// Authenticator shared by the roles and the filter.
pub type SharedAuth = Arc<dyn Authenticator + Send + Sync>;

/// A UDP transport of one node.
pub struct UdpTransport {
    sock: UdpSocket,
    peer: SocketAddr,
    auth: SharedAuth,
    filter: PacketFilter,
    /// Counters of this node's socket.
    pub counters: Counters,
    inbox: Vec<Vec<u8>>,
    /// Filter results of the inbox datagrams, same order.
    pub accepted: Vec<Accepted>,
    buf: Vec<u8>,
}

impl UdpTransport {
    /// Bind `listen` (port 0: ephemeral) and send to `peer`.
    pub fn bind(
        listen: SocketAddr,
        peer: SocketAddr,
        auth: SharedAuth,
        filter: PacketFilter,
    ) -> std::io::Result<Self> {
        let sock = UdpSocket::bind(listen)?;
        sock.set_nonblocking(true)?;
        Ok(UdpTransport {
            sock,
            peer,
            auth,
            filter,
            counters: Counters::default(),
            inbox: Vec::new(),
            accepted: Vec::new(),
            buf: vec![0u8; 65_536],
        })
    }

    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.sock.local_addr()
    }

    pub fn peer(&self) -> SocketAddr {
        self.peer
    }

    /// Send raw bytes to the peer (counted in `sent`).
    pub fn send_raw(&mut self, d: &[u8]) {
        match self.sock.send_to(d, self.peer) {
            Ok(_) => self.counters.sent += 1,
            Err(_) => self.counters.add("send_errors", 1),
        }
    }

    /// Read datagrams until the node clock reads `deadline_ns`. Sync datagrams go to
    /// `on_sync(datagram, receive_time, self)`; codec datagrams are filtered at the tick
    /// `base.tick_at(receive_time)` and queued for [`Transport::recv`].
    pub fn poll_until(
        &mut self,
        clock: &NodeClock,
        base: &TimeBase,
        deadline_ns: i64,
        on_sync: &mut dyn FnMut(&[u8], i64, &mut UdpTransport),
        stop: &dyn Fn() -> bool,
    ) {
        loop {
            let now = clock.now_ns();
            let left = deadline_ns - now;
            if left <= 0 || stop() {
                return;
            }
            // Wake at least every 20 ms to notice a stop request.
            let wait = (left as u64).min(20_000_000);
            if !crate::wait::readable(&self.sock, Duration::from_nanos(wait)) {
                continue;
            }
            let n = match self.sock.recv_from(&mut self.buf) {
                Ok((n, _)) => n,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => continue,
                Err(_) => {
                    // ICMP port unreachable from an earlier send (peer not up yet).
                    self.counters.add("recv_errors", 1);
                    continue;
                }
            };
            let t_recv = clock.now_ns();
            self.counters.received += 1;
            let d = self.buf[..n].to_vec();
            if is_sync(&d) {
                on_sync(&d, t_recv, self);
                continue;
            }
            let tick = base.tick_at(t_recv);
            let auth = self.auth.clone();
            if let Some(a) = self
                .filter
                .check(auth.as_ref(), tick, &d, &mut self.counters)
            {
                self.inbox.push(d);
                self.accepted.push(a);
            }
        }
    }

    /// Datagrams waiting in the inbox.
    pub fn pending(&self) -> usize {
        self.inbox.len()
    }
}

impl Transport for UdpTransport {
    fn send(&mut self, _now: Tick, datagram: &[u8]) {
        self.send_raw(datagram);
    }

    /// Every accepted datagram received since the previous call (the inbox); the filter
    /// results stay readable in `accepted` until the next `recv`.
    fn recv(&mut self, _now: Tick, into: &mut Vec<Vec<u8>>) {
        into.append(&mut self.inbox);
    }
}

impl UdpTransport {
    /// Clear the filter results of the previous sample (call after `recv`'s consumer).
    pub fn clear_accepted(&mut self) {
        self.accepted.clear();
    }
}
