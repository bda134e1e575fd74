//! The loopback TCP link: one robot served at a time, each connection on a fresh
//! session, keep-alive and timeouts from the robot profile, and a newer connection
//! replacing one that has gone silent (a half-open link after a network blip).

use crate::record::Recorder;
use crate::serve::{End, Link, Watch};
use crate::session::Session;
use crate::{error, info, warn};
use awda_schema::profile::LinkLimits;
use std::io::{self, BufWriter, Write};
use std::net::{SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

/// How often a served link looks for a newer connection.
const POLL: Duration = Duration::from_millis(20);

/// The addresses `text` (`HOST:PORT`) resolves to; refused unless every one is a
/// loopback address (the check is on the resolved addresses, not on the spelling).
pub fn loopback_addrs(text: &str) -> Result<Vec<SocketAddr>, String> {
    let addrs: Vec<SocketAddr> = text
        .to_socket_addrs()
        .map_err(|e| format!("{text}: {e}"))?
        .collect();
    if addrs.is_empty() {
        return Err(format!("{text}: resolves to no address"));
    }
    if let Some(a) = addrs.iter().find(|a| !is_loopback(a)) {
        return Err(format!(
            "{text} resolves to {a}, not a loopback address: the runtime listens on loopback only (use a tunnel and a token to reach it from elsewhere)"
        ));
    }
    Ok(addrs)
}

fn is_loopback(a: &SocketAddr) -> bool {
    match a {
        SocketAddr::V4(v4) => v4.ip().is_loopback(),
        SocketAddr::V6(v6) => {
            v6.ip().is_loopback() || v6.ip().to_ipv4_mapped().is_some_and(|v4| v4.is_loopback())
        }
    }
}

/// Turns TCP keep-alive on with the profile's timing (off when `keepalive_idle_s` is 0),
/// so the kernel drops a peer that vanished without closing.
pub fn set_keepalive(stream: &TcpStream, l: &LinkLimits) -> io::Result<()> {
    use std::os::fd::AsRawFd;
    let fd = stream.as_raw_fd();
    let on = i32::from(l.keepalive_idle_s > 0);
    setsockopt(fd, libc::SOL_SOCKET, libc::SO_KEEPALIVE, on)?;
    if on == 1 {
        let clamp = |v: u32| v.clamp(1, i32::MAX as u32) as i32;
        setsockopt(
            fd,
            libc::IPPROTO_TCP,
            libc::TCP_KEEPIDLE,
            clamp(l.keepalive_idle_s),
        )?;
        setsockopt(
            fd,
            libc::IPPROTO_TCP,
            libc::TCP_KEEPINTVL,
            clamp(l.keepalive_interval_s),
        )?;
        setsockopt(
            fd,
            libc::IPPROTO_TCP,
            libc::TCP_KEEPCNT,
            clamp(l.keepalive_probes),
        )?;
    }
    Ok(())
}

fn setsockopt(fd: i32, level: i32, name: i32, value: i32) -> io::Result<()> {
    // SAFETY: `fd` is an open socket owned by the caller's stream, and the option value
    // is a plain i32 whose size is passed along.
    let rc = unsafe {
        libc::setsockopt(
            fd,
            level,
            name,
            (&value as *const i32).cast(),
            std::mem::size_of::<i32>() as libc::socklen_t,
        )
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Gives a served connection up when it has been silent for the profile's idle
/// timeout, or for its stale time while a newer connection waits.
struct Takeover<'a> {
    listener: &'a TcpListener,
    pending: Option<(TcpStream, SocketAddr)>,
    limits: LinkLimits,
}

impl Watch for Takeover<'_> {
    fn every(&self, silent: Duration) -> Option<Duration> {
        // with a robot waiting, wake up exactly when the served one turns stale
        let stale = Duration::from_millis(u64::from(self.limits.stale_ms));
        Some(match self.pending {
            Some(_) => POLL
                .min(stale.saturating_sub(silent))
                .max(Duration::from_millis(1)),
            None => POLL,
        })
    }

    fn give_up(&mut self, silent: Duration) -> bool {
        // keep only the newest waiting connection
        while let Ok((s, peer)) = self.listener.accept() {
            if let Some((_, old)) = self.pending.replace((s, peer)) {
                warn!("connection from {old} replaced by a newer one from {peer} before it was served");
            }
        }
        let ms = silent.as_millis() as u64;
        if self.pending.is_some() && ms >= u64::from(self.limits.stale_ms) {
            warn!("no byte for {ms} ms while another robot waits: dropping the stale connection");
            return true;
        }
        let idle = u64::from(self.limits.idle_timeout_ms);
        if idle > 0 && ms >= idle {
            warn!("no byte for {ms} ms: closing the idle connection");
            return true;
        }
        false
    }
}

/// What serving over TCP ended with.
pub struct Served {
    /// Connections served.
    pub connections: usize,
    /// A `Hello` was refused on the last connection.
    pub refused: bool,
}

/// Serves connections on `listener` until an error, or after the first one when
/// `once` (a recording holds one connection).
pub fn serve<Rec: Write>(
    listener: &TcpListener,
    session: &mut Session,
    limits: LinkLimits,
    mut recorder: Option<&mut Recorder<Rec>>,
    clock: Instant,
    once: bool,
) -> io::Result<Served> {
    let mut link = Link::default();
    let mut takeover = Takeover {
        listener,
        pending: None,
        limits,
    };
    let mut served = Served {
        connections: 0,
        refused: false,
    };
    loop {
        let (stream, peer) = match takeover.pending.take() {
            Some(p) => p,
            None => {
                listener.set_nonblocking(false)?;
                let accepted = listener.accept();
                listener.set_nonblocking(true)?;
                accepted?
            }
        };
        served.connections += 1;
        info!("robot connected from {peer}");
        session.reset();
        link.reset();
        let end = serve_one(
            &mut link,
            session,
            stream,
            &mut takeover,
            recorder.as_deref_mut(),
            clock,
        );
        served.refused = session.refused();
        match end {
            Ok(End::Eof) => info!("robot at {peer} disconnected"),
            Ok(End::Closed) => info!("closed the connection from {peer}"),
            Ok(End::GivenUp) => info!("gave up the connection from {peer}"),
            Err(e) => error!("link from {peer}: {e}"),
        }
        if once {
            return Ok(served);
        }
    }
}

fn serve_one<Rec: Write>(
    link: &mut Link,
    session: &mut Session,
    stream: TcpStream,
    takeover: &mut Takeover,
    recorder: Option<&mut Recorder<Rec>>,
    clock: Instant,
) -> io::Result<End> {
    stream.set_nonblocking(false)?;
    let _ = stream.set_nodelay(true);
    if let Err(e) = set_keepalive(&stream, &takeover.limits) {
        warn!("keep-alive not set: {e}");
    }
    let mut rx = stream.try_clone()?;
    let end = link.serve(
        session,
        &mut rx,
        BufWriter::new(&stream),
        recorder,
        clock,
        takeover,
    );
    let _ = stream.shutdown(std::net::Shutdown::Both);
    end
}

#[cfg(test)]
mod tests {
    use super::*;

    fn getsockopt(s: &TcpStream, level: i32, name: i32) -> i32 {
        use std::os::fd::AsRawFd;
        let mut v: i32 = -1;
        let mut len = std::mem::size_of::<i32>() as libc::socklen_t;
        // SAFETY: an open socket, a plain i32 and its size.
        let rc = unsafe {
            libc::getsockopt(
                s.as_raw_fd(),
                level,
                name,
                (&mut v as *mut i32).cast(),
                &mut len,
            )
        };
        assert_eq!(rc, 0);
        v
    }

    #[test]
    fn only_loopback_addresses_are_accepted_after_resolution() {
        for ok in ["127.0.0.1:0", "127.0.0.2:0", "localhost:0", "[::1]:0"] {
            let addrs = loopback_addrs(ok).unwrap_or_else(|e| panic!("{ok}: {e}"));
            assert!(addrs.iter().all(is_loopback), "{ok}");
        }
        for bad in [
            "0.0.0.0:7000",
            "10.1.2.3:7000",
            "[::]:7000",
            "[::ffff:10.0.0.1]:7000",
        ] {
            let e = loopback_addrs(bad).unwrap_err();
            assert!(e.contains("loopback only"), "{bad}: {e}");
        }
        assert!(loopback_addrs("no-port").is_err());
        assert!(is_loopback(&"[::ffff:127.0.0.1]:1".parse().unwrap()));
    }

    #[test]
    fn keepalive_follows_the_profile() {
        let l = TcpListener::bind("127.0.0.1:0").unwrap();
        let c = TcpStream::connect(l.local_addr().unwrap()).unwrap();
        let limits = LinkLimits {
            keepalive_idle_s: 7,
            keepalive_interval_s: 2,
            keepalive_probes: 4,
            ..LinkLimits::default()
        };
        set_keepalive(&c, &limits).unwrap();
        assert_eq!(getsockopt(&c, libc::SOL_SOCKET, libc::SO_KEEPALIVE), 1);
        assert_eq!(getsockopt(&c, libc::IPPROTO_TCP, libc::TCP_KEEPIDLE), 7);
        assert_eq!(getsockopt(&c, libc::IPPROTO_TCP, libc::TCP_KEEPINTVL), 2);
        assert_eq!(getsockopt(&c, libc::IPPROTO_TCP, libc::TCP_KEEPCNT), 4);
        let off = LinkLimits {
            keepalive_idle_s: 0,
            ..limits
        };
        set_keepalive(&c, &off).unwrap();
        assert_eq!(getsockopt(&c, libc::SOL_SOCKET, libc::SO_KEEPALIVE), 0);
    }
}
