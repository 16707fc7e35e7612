//! Free ports, waiting for a listener (TCP, UDP or a Unix socket), and the client settings every
//! process of a test gets.

use std::net::{TcpListener, TcpStream, UdpSocket};
use std::os::unix::net::UnixStream;
use std::path::Path;
use std::time::Duration;

use super::poll::poll;

/// How often a wait for a listener looks again.
const PORT_POLL: Duration = Duration::from_millis(20);

/// A TCP port on 127.0.0.1 that was free a moment ago.
pub fn free_port() -> u16 {
    let listener = TcpListener::bind("127.0.0.1:0").expect("can bind an ephemeral port");
    listener.local_addr().expect("bound socket has an address").port()
}

/// A port number that was free a moment ago on 127.0.0.1 for both UDP and TCP (a QUIC and a
/// TLS endpoint on the same number, as the secured router listens).
pub fn free_udp_and_tcp_port() -> u16 {
    loop {
        let udp = UdpSocket::bind("127.0.0.1:0").expect("can bind an ephemeral UDP port");
        let port = udp.local_addr().expect("bound socket has an address").port();
        if TcpListener::bind(("127.0.0.1", port)).is_ok() {
            return port;
        }
    }
}

/// Waits until something accepts TCP connections on `127.0.0.1:port`.
pub fn wait_port(port: u16, timeout: Duration) {
    poll(&format!("a listener on TCP port {port}"), timeout, PORT_POLL, || {
        TcpStream::connect(("127.0.0.1", port)).map(drop)
    });
}

/// Waits until something accepts connections on the Unix socket at `path` (a router listening on
/// `unixsock-stream/PATH`).
pub fn wait_unix_socket(path: &Path, timeout: Duration) {
    poll(&format!("a listener on the Unix socket {}", path.display()), timeout, PORT_POLL, || {
        UnixStream::connect(path).map(drop)
    });
}

/// Waits until a UDP socket of this network namespace is bound to `port` (a QUIC listener:
/// there is no connection to probe it with), from the kernel's socket tables.
pub fn wait_udp_port(port: u16, timeout: Duration) {
    poll(&format!("a socket bound to UDP port {port}"), timeout, PORT_POLL, || {
        udp_port_bound(port).then_some(()).ok_or("not bound")
    });
}

/// Whether `/proc/net/udp` or `/proc/net/udp6` lists a socket with local port `port`.
fn udp_port_bound(port: u16) -> bool {
    let suffix = format!(":{port:04X}");
    ["/proc/net/udp", "/proc/net/udp6"].iter().any(|table| {
        std::fs::read_to_string(table).is_ok_and(|text| {
            text.lines()
                .skip(1)
                .any(|l| l.split_whitespace().nth(1).is_some_and(|local| local.ends_with(&suffix)))
        })
    })
}

/// `--connect ENDPOINT --no-multicast-scouting`, the flags every client in a test gets.
pub fn client_flags(endpoint: &str) -> Vec<String> {
    vec!["--connect".into(), endpoint.into(), "--no-multicast-scouting".into()]
}

/// The same client, for a session inside the test itself: client mode, connected to
/// `endpoint`, multicast scouting off (as `perimeter`'s own flags configure it).
pub fn client_config(endpoint: &str) -> zenoh::Config {
    let mut config = zenoh::Config::default();
    for (key, value) in [
        ("mode", "\"client\"".to_string()),
        ("connect/endpoints", format!("[{endpoint:?}]")),
        ("scouting/multicast/enabled", "false".into()),
    ] {
        config.insert_json5(key, &value).unwrap_or_else(|e| panic!("{key} = {value}: {e}"));
    }
    config
}
