//! Endpoints parsed, not matched: `tcp/ADDRESS:PORT` or `tls/ADDRESS:PORT` (a `#` and Zenoh's
//! options after it allowed), the address an IP literal (`127.0.0.1`, `[::1]`) or `localhost`.
//! A host name is refused: it is not resolved here (a name that looks like loopback, such as
//! `127.0.0.1.example.org`, resolves wherever its owner says). Loopback is the address's, not
//! its text's.

use std::net::{IpAddr, Ipv4Addr};

/// An endpoint: its scheme, address and port.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Endpoint {
    pub scheme: &'static str,
    pub ip: IpAddr,
    pub port: u16,
}

impl Endpoint {
    pub fn is_loopback(&self) -> bool {
        self.ip.is_loopback()
    }
}

/// `e` parsed, or why not (naming it).
pub fn parse(e: &str) -> Result<Endpoint, String> {
    let bad = |why: &str| format!("endpoint {e:?}: {why}");
    let (scheme, rest) = e.split_once('/').ok_or_else(|| bad("give tcp/ADDRESS:PORT or tls/ADDRESS:PORT"))?;
    let scheme = match scheme {
        "tcp" => "tcp",
        "tls" => "tls",
        _ => return Err(bad("the scheme is tcp or tls")),
    };
    let addr = rest.split('#').next().unwrap_or(rest);
    let (host, port) = addr.rsplit_once(':').ok_or_else(|| bad("give tcp/ADDRESS:PORT or tls/ADDRESS:PORT"))?;
    let port: u16 = port.parse().map_err(|_| bad("the port is a number from 0 to 65535"))?;
    let ip = if host == "localhost" {
        IpAddr::V4(Ipv4Addr::LOCALHOST)
    } else if let Some(v6) = host.strip_prefix('[').and_then(|h| h.strip_suffix(']')) {
        v6.parse().map_err(|_| bad("not an IPv6 address in brackets"))?
    } else {
        host.parse::<Ipv4Addr>().map(IpAddr::V4).map_err(|_| {
            bad("the address must be an IP address (127.0.0.1, [::1]) or localhost: a host name is not resolved here")
        })?
    };
    Ok(Endpoint { scheme, ip, port })
}
