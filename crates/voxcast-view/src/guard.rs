//! Who may talk to the viewer: the secret token from the printed URL (on every HTTP request
//! and the WebSocket, compared in constant time), a Host header naming the bound address or
//! localhost (against DNS rebinding), and for the WebSocket an Origin that is the page's own
//! (against other sites' pages opening a socket to it).

use std::net::SocketAddr;

use subtle::ConstantTimeEq;

/// The access token: 128 random bits from the operating system, as 32 hex digits.
#[derive(Clone)]
pub struct Token(String);

impl Token {
    /// A fresh random token.
    pub fn generate() -> anyhow::Result<Token> {
        let mut bytes = [0u8; 16];
        getrandom::fill(&mut bytes)
            .map_err(|e| anyhow::anyhow!("no random numbers for the access token: {e}"))?;
        Ok(Token(bytes.iter().map(|b| format!("{b:02x}")).collect()))
    }

    /// The token as it appears in the URL.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// Does `given` equal the token? Constant time in the token's contents.
    pub fn matches(&self, given: &str) -> bool {
        given.len() == self.0.len() && bool::from(given.as_bytes().ct_eq(self.0.as_bytes()))
    }
}

/// The `token` parameter of a query string, if present.
pub fn query_token(query: Option<&str>) -> Option<&str> {
    query?.split('&').find_map(|kv| kv.strip_prefix("token="))
}

/// The Host header values the server answers to: the bound address and, on a loopback
/// address, `localhost` and both loopback spellings, each with the port.
pub fn allowed_hosts(addr: SocketAddr) -> Vec<String> {
    let port = addr.port();
    let mut hosts = vec![match addr {
        SocketAddr::V4(a) => format!("{}:{port}", a.ip()),
        SocketAddr::V6(a) => format!("[{}]:{port}", a.ip()),
    }];
    if addr.ip().is_loopback() {
        for h in ["localhost", "127.0.0.1", "[::1]"] {
            let h = format!("{h}:{port}");
            if !hosts.contains(&h) {
                hosts.push(h);
            }
        }
    }
    hosts
}

/// Why a request was refused.
#[derive(Debug, PartialEq, Eq)]
pub enum Refusal {
    /// The Host header is missing or names another host.
    Host,
    /// The token is missing or wrong.
    Token,
    /// The WebSocket's Origin is missing or not the page's.
    Origin,
}

impl Refusal {
    /// What the refused client is told.
    pub fn message(&self) -> &'static str {
        match self {
            Refusal::Host => "refused: the Host header must name this viewer's address",
            Refusal::Token => "refused: the URL's token is missing or wrong (use the URL that `voxcast view` printed)",
            Refusal::Origin => "refused: the WebSocket must come from the viewer's own page",
        }
    }
}

/// Checks one request: Host, then token, then (for the WebSocket) Origin.
pub fn check(
    hosts: &[String],
    token: &Token,
    host: Option<&str>,
    query: Option<&str>,
    origin: Option<Option<&str>>,
) -> Result<(), Refusal> {
    let host = host.ok_or(Refusal::Host)?;
    if !hosts.iter().any(|h| h.eq_ignore_ascii_case(host)) {
        return Err(Refusal::Host);
    }
    if !query_token(query).is_some_and(|t| token.matches(t)) {
        return Err(Refusal::Token);
    }
    if let Some(origin) = origin {
        let own = format!("http://{host}");
        if !origin.is_some_and(|o| o.eq_ignore_ascii_case(&own)) {
            return Err(Refusal::Origin);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_128_random_bits_and_compare_exactly() {
        let a = Token::generate().unwrap();
        let b = Token::generate().unwrap();
        assert_eq!(a.as_str().len(), 32);
        assert!(a.as_str().chars().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a.as_str(), b.as_str());
        assert!(a.matches(a.as_str()));
        assert!(!a.matches(b.as_str()));
        assert!(!a.matches(&a.as_str()[..31]));
        assert!(!a.matches(&format!("{}0", a.as_str())));
        assert!(!a.matches(""));
    }

    #[test]
    fn host_token_and_origin_are_all_checked() {
        let token = Token::generate().unwrap();
        let hosts = allowed_hosts("127.0.0.1:8123".parse().unwrap());
        let q = format!("x=1&token={}", token.as_str());
        let q = Some(q.as_str());
        let ok = |host, origin| check(&hosts, &token, Some(host), q, origin);
        assert_eq!(ok("127.0.0.1:8123", None), Ok(()));
        assert_eq!(ok("localhost:8123", None), Ok(()));
        assert_eq!(ok("evil.example:8123", None), Err(Refusal::Host));
        assert_eq!(ok("127.0.0.1:9999", None), Err(Refusal::Host));
        assert_eq!(check(&hosts, &token, None, q, None), Err(Refusal::Host));
        assert_eq!(
            check(
                &hosts,
                &token,
                Some("127.0.0.1:8123"),
                Some("token=00"),
                None
            ),
            Err(Refusal::Token)
        );
        assert_eq!(
            check(&hosts, &token, Some("127.0.0.1:8123"), None, None),
            Err(Refusal::Token)
        );
        assert_eq!(
            ok("localhost:8123", Some(Some("http://localhost:8123"))),
            Ok(())
        );
        assert_eq!(
            ok("localhost:8123", Some(Some("http://evil.example"))),
            Err(Refusal::Origin)
        );
        assert_eq!(
            ok("localhost:8123", Some(Some("http://127.0.0.1:8123"))),
            Err(Refusal::Origin)
        );
        assert_eq!(ok("localhost:8123", Some(None)), Err(Refusal::Origin));
    }

    #[test]
    fn another_address_answers_only_to_itself() {
        let hosts = allowed_hosts("192.168.1.5:80".parse().unwrap());
        assert_eq!(hosts, vec!["192.168.1.5:80".to_string()]);
    }
}
