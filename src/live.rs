//! Live input: UDP receiver threads feeding a bounded queue, packet-loss
//! counting from frame_id and measurement_id gaps, the sensor's metadata
//! over its HTTP API, and the replay of a recording onto the network.
//!
//! The receiver threads only receive and enqueue: they never wait for the
//! consumer. When the queue is full a datagram is dropped and counted
//! (`queue_overflow_*`), so a slow disk shows up in the counts, never as
//! silent loss.

use std::collections::BTreeMap;
use std::io::Read;
use std::net::{IpAddr, SocketAddr, ToSocketAddrs, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::io::pcap::{Datagram, PcapError, UdpReader};

/// Why live input or replay failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LiveError {
    /// A socket could not be made or bound.
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// The system's reason.
        source: std::io::Error,
    },
    /// The sensor's HTTP API did not give the metadata.
    #[error("GET {url} (timeout {timeout_s} s): {why}")]
    Http {
        /// The URL asked.
        url: String,
        /// The timeout, s.
        timeout_s: f64,
        /// What went wrong.
        why: String,
    },
    /// A host name did not resolve.
    #[error("cannot resolve {host}: {why}")]
    Resolve {
        /// The host.
        host: String,
        /// Why.
        why: String,
    },
    /// Sending failed.
    #[error("sending to {addr}: {source}")]
    Send {
        /// The destination.
        addr: SocketAddr,
        /// The system's reason.
        source: std::io::Error,
    },
    /// The recording could not be read.
    #[error(transparent)]
    Pcap(#[from] PcapError),
}

/// One datagram as received, with the moment it was.
#[derive(Clone, Debug)]
pub struct Received {
    /// The datagram (`timestamp_ns`: receive time, ns since the epoch).
    pub datagram: Datagram,
    /// When it was received.
    pub at: Instant,
}

/// The receiver threads' counters (shared, read at any time).
#[derive(Debug, Default)]
pub struct ReceiverCounts {
    /// Datagrams received on the lidar port.
    pub lidar: AtomicU64,
    /// Datagrams received on the IMU port.
    pub imu: AtomicU64,
    /// Lidar datagrams dropped because the queue was full.
    pub queue_overflow_lidar: AtomicU64,
    /// IMU datagrams dropped because the queue was full.
    pub queue_overflow_imu: AtomicU64,
    /// Receive errors other than time-outs.
    pub receive_errors: AtomicU64,
}

/// Receiver threads on a lidar and an IMU port.
#[derive(Debug)]
pub struct UdpReceiver {
    /// The queue the threads fill.
    pub queue: Receiver<Received>,
    /// The counters.
    pub counts: Arc<ReceiverCounts>,
    /// The receive buffer the system gave the lidar socket, bytes.
    pub lidar_buffer_bytes: usize,
    /// The receive buffer the system gave the IMU socket, bytes.
    pub imu_buffer_bytes: usize,
    /// The bound lidar address.
    pub lidar_addr: SocketAddr,
    /// The bound IMU address.
    pub imu_addr: SocketAddr,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    pool: PayloadPool,
    /// Buffers the pool keeps at most (the queue's capacity).
    pool_max: usize,
}

/// Payload buffers given back by the consumer ([`UdpReceiver::recycle`])
/// for the receiver threads to fill again: no allocation per datagram once
/// the queue's worth of buffers is in circulation.
type PayloadPool = Arc<Mutex<Vec<Vec<u8>>>>;

fn bind(addr: SocketAddr, buffer_bytes: usize) -> Result<(UdpSocket, usize), LiveError> {
    use socket2::{Domain, Protocol, Socket, Type};
    let e = |source| LiveError::Bind { addr, source };
    let s = Socket::new(Domain::for_address(addr), Type::DGRAM, Some(Protocol::UDP)).map_err(e)?;
    // The system may give less (net.core.rmem_max): what it gave is read
    // back and reported.
    let _ = s.set_recv_buffer_size(buffer_bytes);
    let got = s.recv_buffer_size().map_err(e)?;
    s.bind(&addr.into()).map_err(e)?;
    s.set_read_timeout(Some(Duration::from_millis(50)))
        .map_err(e)?;
    Ok((s.into(), got))
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

fn receive_loop(
    socket: UdpSocket,
    port: u16,
    is_lidar: bool,
    tx: SyncSender<Received>,
    counts: Arc<ReceiverCounts>,
    stop: Arc<AtomicBool>,
    pool: PayloadPool,
) {
    let mut buf = vec![0u8; 65536];
    while !stop.load(Ordering::Relaxed) {
        match socket.recv_from(&mut buf) {
            Ok((n, from)) => {
                let at = Instant::now();
                let (got, overflow) = if is_lidar {
                    (&counts.lidar, &counts.queue_overflow_lidar)
                } else {
                    (&counts.imu, &counts.queue_overflow_imu)
                };
                got.fetch_add(1, Ordering::Relaxed);
                let mut payload = pool
                    .lock()
                    .ok()
                    .and_then(|mut p| p.pop())
                    .unwrap_or_default();
                payload.clear();
                payload.extend_from_slice(&buf[..n]);
                let r = Received {
                    datagram: Datagram {
                        timestamp_ns: now_ns(),
                        src_port: from.port(),
                        dst_port: port,
                        payload,
                    },
                    at,
                };
                match tx.try_send(r) {
                    Ok(()) => {}
                    Err(TrySendError::Full(_)) => {
                        overflow.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(TrySendError::Disconnected(_)) => return,
                }
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(_) => {
                counts.receive_errors.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

impl UdpReceiver {
    /// Binds `listen` on both ports (0: any free port), asks for
    /// `buffer_bytes` of receive buffer each, and starts one receiver
    /// thread per socket feeding a queue of `queue_capacity` datagrams.
    pub fn start(
        listen: IpAddr,
        lidar_port: u16,
        imu_port: u16,
        buffer_bytes: usize,
        queue_capacity: usize,
    ) -> Result<Self, LiveError> {
        let (lidar, lidar_buffer_bytes) = bind(SocketAddr::new(listen, lidar_port), buffer_bytes)?;
        let (imu, imu_buffer_bytes) = bind(SocketAddr::new(listen, imu_port), buffer_bytes)?;
        let addr = |s: &UdpSocket, port| {
            s.local_addr().map_err(|source| LiveError::Bind {
                addr: SocketAddr::new(listen, port),
                source,
            })
        };
        let (lidar_addr, imu_addr) = (addr(&lidar, lidar_port)?, addr(&imu, imu_port)?);
        let (tx, queue) = sync_channel(queue_capacity.max(1));
        let counts = Arc::new(ReceiverCounts::default());
        let stop = Arc::new(AtomicBool::new(false));
        let pool: PayloadPool = Arc::new(Mutex::new(Vec::new()));
        let mut threads = Vec::new();
        for (socket, port, is_lidar) in [
            (lidar, lidar_addr.port(), true),
            (imu, imu_addr.port(), false),
        ] {
            let (tx, counts, stop, pool) = (tx.clone(), counts.clone(), stop.clone(), pool.clone());
            threads.push(std::thread::spawn(move || {
                receive_loop(socket, port, is_lidar, tx, counts, stop, pool)
            }));
        }
        Ok(UdpReceiver {
            queue,
            counts,
            lidar_buffer_bytes,
            imu_buffer_bytes,
            lidar_addr,
            imu_addr,
            stop,
            threads,
            pool,
            pool_max: queue_capacity.max(1),
        })
    }

    /// Gives a received datagram's payload back for the receiver threads to
    /// fill again (kept up to the queue's capacity; more are dropped).
    pub fn recycle(&self, payload: Vec<u8>) {
        if let Ok(mut pool) = self.pool.lock() {
            if pool.len() < self.pool_max {
                pool.push(payload);
            }
        }
    }

    /// Stops the threads and waits for them (at most one read time-out).
    pub fn stop(self) -> Arc<ReceiverCounts> {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads {
            let _ = t.join();
        }
        self.counts
    }
}

/// Lost lidar packets, from gaps in (frame_id, measurement_id) of the
/// packets that arrive (16 columns each).
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct PacketLoss {
    /// Packets of a frame.
    #[serde(skip)]
    packets_per_frame: u32,
    #[serde(skip)]
    expected: Option<(u16, u32)>,
    /// Packets never received.
    pub packets_lost: u64,
    /// Whole frames never received.
    pub frames_lost: u64,
    /// Packets that came back in time (frame_id going backwards, or a
    /// measurement_id already passed): duplicates or reordering.
    pub packets_out_of_order: u64,
    /// Packets of the first frame before the first one received: the
    /// stream began in the middle of a frame (the receiver started late:
    /// these were sent, but not to a listening socket). Not counted in
    /// `packets_lost`.
    pub packets_before_start: u64,
}

impl PacketLoss {
    /// A counter for frames of `columns` columns.
    pub fn new(columns: u32) -> Self {
        PacketLoss {
            packets_per_frame: (columns / 16).max(1),
            ..PacketLoss::default()
        }
    }

    /// Takes one packet's frame_id and first measurement_id.
    pub fn observe(&mut self, frame_id: u16, first_measurement_id: u16) {
        let p = self.packets_per_frame;
        let i = u32::from(first_measurement_id) / 16;
        if let Some((f, next)) = self.expected {
            let d = frame_id.wrapping_sub(f);
            if d == 0 {
                if i >= next {
                    self.packets_lost += u64::from(i - next);
                } else {
                    self.packets_out_of_order += 1;
                    return;
                }
            } else if d < 0x8000 {
                let rest = u64::from(p.saturating_sub(next));
                self.packets_lost += rest + u64::from(d - 1) * u64::from(p) + u64::from(i);
                self.frames_lost += u64::from(d - 1);
            } else {
                self.packets_out_of_order += 1;
                return;
            }
        } else {
            self.packets_before_start = u64::from(i);
        }
        self.expected = Some((frame_id, i + 1));
    }
}

/// `GET http://HOST[:PORT]/api/v1/sensor/metadata` within `timeout`.
pub fn fetch_metadata(host: &str, timeout: Duration) -> Result<String, LiveError> {
    let url = format!("http://{host}/api/v1/sensor/metadata");
    let fail = |why: String| LiveError::Http {
        url: url.clone(),
        timeout_s: timeout.as_secs_f64(),
        why,
    };
    let agent = ureq::AgentBuilder::new()
        .timeout_connect(timeout)
        .timeout(timeout)
        .build();
    let response = agent.get(&url).call().map_err(|e| match e {
        ureq::Error::Status(code, _) => fail(format!("the sensor answered HTTP {code}")),
        ureq::Error::Transport(t) => {
            let text = t.to_string();
            if text.contains("timed out") || text.contains("Timeout") || text.contains("WouldBlock")
            {
                fail(format!("the sensor did not answer in time ({text})"))
            } else {
                fail(text)
            }
        }
    })?;
    let mut body = String::new();
    response
        .into_reader()
        .take(16 << 20)
        .read_to_string(&mut body)
        .map_err(|e| {
            if matches!(
                e.kind(),
                std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock
            ) {
                fail(format!("the sensor did not answer in time ({e})"))
            } else {
                fail(e.to_string())
            }
        })?;
    Ok(body)
}

/// What a replay sent.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ReplayStats {
    /// Datagrams sent.
    pub datagrams: u64,
    /// Payload bytes sent.
    pub bytes: u64,
    /// Datagrams sent per destination port.
    pub by_port: BTreeMap<u16, u64>,
    /// Recorded span, s.
    pub recorded_s: f64,
    /// Wall time of the replay, s.
    pub wall_s: f64,
    /// Most a datagram was sent after its time, ms.
    pub max_late_ms: f64,
}

/// Sends every UDP payload of a recording to `host`, each on its recorded
/// destination port, at its recorded time divided by `rate` (`None`: as
/// fast as possible).
pub fn replay<R: Read>(
    recording: R,
    host: &str,
    rate: Option<f64>,
) -> Result<ReplayStats, LiveError> {
    let mut reader = UdpReader::new(recording)?;
    let mut targets: BTreeMap<u16, SocketAddr> = BTreeMap::new();
    let mut socket: Option<UdpSocket> = None;
    let mut stats = ReplayStats::default();
    let mut first: Option<(u64, Instant)> = None;
    let mut last_ts = 0;
    while let Some(d) = reader.next_datagram()? {
        let addr = match targets.get(&d.dst_port) {
            Some(a) => *a,
            None => {
                let a = (host, d.dst_port)
                    .to_socket_addrs()
                    .map_err(|e| LiveError::Resolve {
                        host: host.into(),
                        why: e.to_string(),
                    })?
                    .next()
                    .ok_or_else(|| LiveError::Resolve {
                        host: host.into(),
                        why: "no address".into(),
                    })?;
                targets.insert(d.dst_port, a);
                a
            }
        };
        let s = match &socket {
            Some(s) => s,
            None => {
                let any: SocketAddr = if addr.is_ipv4() {
                    ([0, 0, 0, 0], 0).into()
                } else {
                    (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
                };
                let s =
                    UdpSocket::bind(any).map_err(|source| LiveError::Bind { addr: any, source })?;
                socket.insert(s)
            }
        };
        let (t0, start) = *first.get_or_insert((d.timestamp_ns, Instant::now()));
        last_ts = d.timestamp_ns;
        if let Some(rate) = rate {
            let due = start
                + Duration::from_secs_f64(d.timestamp_ns.saturating_sub(t0) as f64 * 1e-9 / rate);
            loop {
                let now = Instant::now();
                if now >= due {
                    let late = (now - due).as_secs_f64() * 1e3;
                    stats.max_late_ms = stats.max_late_ms.max(late);
                    break;
                }
                let wait = due - now;
                if wait > Duration::from_micros(1500) {
                    std::thread::sleep(wait - Duration::from_micros(1000));
                } else {
                    std::thread::yield_now();
                }
            }
        }
        s.send_to(&d.payload, addr)
            .map_err(|source| LiveError::Send { addr, source })?;
        stats.datagrams += 1;
        stats.bytes += d.payload.len() as u64;
        *stats.by_port.entry(d.dst_port).or_default() += 1;
    }
    if let Some((t0, start)) = first {
        stats.recorded_s = last_ts.saturating_sub(t0) as f64 * 1e-9;
        stats.wall_s = start.elapsed().as_secs_f64();
    }
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_in_frame_and_measurement_ids_are_lost_packets() {
        let mut l = PacketLoss::new(512);
        for i in 0..32 {
            l.observe(7, i * 16);
        }
        assert_eq!((l.packets_lost, l.frames_lost), (0, 0));
        assert_eq!(l.packets_before_start, 0);
        // Frame 8: packets 0..=4, then 6.. (5 lost), then the last two of
        // frame 8 lost and frame 9 missing, frame 10 from packet 1.
        for i in (0..5).chain(6..30) {
            l.observe(8, i * 16);
        }
        l.observe(10, 16);
        assert_eq!(l.packets_lost, 1 + 2 + 32 + 1);
        assert_eq!(l.frames_lost, 1);
        l.observe(10, 0);
        assert_eq!(l.packets_out_of_order, 1);
        // frame_id wraps.
        let mut w = PacketLoss::new(256);
        w.observe(u16::MAX, 240);
        w.observe(0, 0);
        assert_eq!(w.packets_lost, 0);
        // That stream began at frame 65535's packet 15: 15 before it.
        assert_eq!(w.packets_before_start, 15);
    }
}
