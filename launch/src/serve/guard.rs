//! Who may use the server. Every request that carries an Origin must come
//! from the page this server serves (so a page elsewhere cannot use the
//! user's browser to drive or read a live run); on a loopback bind the Host
//! must be a loopback name (a page whose DNS name is pointed at 127.0.0.1
//! would otherwise be "same origin"); and when a token is set, every request
//! that changes something must carry it.

use axum::extract::{Request, State};
use axum::http::{HeaderMap, Method, StatusCode, Uri, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::sync::Arc;

/// Shortest token accepted from a file or the environment: guessing one
/// over the network must stay hopeless.
pub const MIN_TOKEN_LEN: usize = 16;
/// Environment variable a token may come from.
pub const TOKEN_ENV: &str = "QUADMPC_SERVE_TOKEN";
/// Query parameter that carries the token (the page forwards its own).
pub const TOKEN_PARAM: &str = "token";

/// What the guard checks, fixed at start.
#[derive(Debug, Clone)]
pub struct Guard {
    /// Required on every request that is not a read.
    pub token: Option<String>,
    /// The server listens on loopback only.
    pub loopback: bool,
}

/// The middleware: refuses a request before any handler sees it.
pub async fn check(State(guard): State<Arc<Guard>>, request: Request, next: Next) -> Response {
    match guard.refusal(request.method(), request.headers(), request.uri()) {
        Some(refused) => refused,
        None => next.run(request).await,
    }
}

/// The refusal, as plain text never taken for a page (it quotes headers).
fn refuse(status: StatusCode, message: String) -> Response {
    let mut response = (
        status,
        [
            (header::CONTENT_TYPE, "text/plain; charset=utf-8"),
            (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
        ],
        format!("{message}\n"),
    )
        .into_response();
    if status == StatusCode::UNAUTHORIZED {
        response
            .headers_mut()
            .insert(header::WWW_AUTHENTICATE, "Bearer".parse().expect("ASCII"));
    }
    response
}

impl Guard {
    fn refusal(&self, method: &Method, headers: &HeaderMap, uri: &Uri) -> Option<Response> {
        // HTTP/1.1 names the host in its header, HTTP/2 in the URI.
        let host = headers
            .get(header::HOST)
            .map(|h| h.to_str().unwrap_or(""))
            .or_else(|| uri.authority().map(|a| a.as_str()));
        if self.loopback
            && let Some(host) = host
            && !is_loopback_host(host)
        {
            return Some(refuse(
                StatusCode::FORBIDDEN,
                format!(
                    "this server listens on loopback only and answers loopback names, not Host '{host}'"
                ),
            ));
        }
        if let Some(origin) = headers.get(header::ORIGIN) {
            let origin = origin.to_str().unwrap_or("");
            if !host.is_some_and(|h| same_origin(origin, h)) {
                return Some(refuse(
                    StatusCode::FORBIDDEN,
                    format!(
                        "Origin '{origin}' is not this server's page ({}): only the page served here may use its API",
                        host.unwrap_or("no Host")
                    ),
                ));
            }
        }
        let reads = matches!(*method, Method::GET | Method::HEAD | Method::OPTIONS);
        if let Some(token) = &self.token
            && !reads
        {
            let bearer = headers
                .get(header::AUTHORIZATION)
                .and_then(|v| v.to_str().ok())
                .and_then(|v| v.split_once(' '))
                .filter(|(scheme, _)| scheme.eq_ignore_ascii_case("bearer"))
                .map(|(_, token)| token);
            let given = bearer.or_else(|| uri.query().and_then(query_token));
            if !given.is_some_and(|g| same_secret(g.as_bytes(), token.as_bytes())) {
                return Some(refuse(
                    StatusCode::UNAUTHORIZED,
                    format!(
                        "{method} needs the server's token: 'Authorization: Bearer TOKEN' or ?{TOKEN_PARAM}=TOKEN (printed at start, or from --token-file / {TOKEN_ENV})"
                    ),
                ));
            }
        }
        None
    }
}

fn query_token(query: &str) -> Option<&str> {
    query.split('&').find_map(|kv| {
        let (k, v) = kv.split_once('=')?;
        (k == TOKEN_PARAM).then_some(v)
    })
}

/// Equal secrets, compared in time that depends on their lengths only (a
/// timing difference must not tell how much of a guess was right).
pub fn same_secret(given: &[u8], token: &[u8]) -> bool {
    if given.len() != token.len() {
        return false;
    }
    let diff = given.iter().zip(token).fold(0u8, |d, (a, b)| d | (a ^ b));
    std::hint::black_box(diff) == 0
}

/// `host` and its port, if any (`[::1]:8080` → `[::1]`, `8080`).
fn split_authority(authority: &str) -> (&str, Option<&str>) {
    let port_at = match authority.rfind(']') {
        Some(close) => authority[close..].find(':').map(|i| close + i),
        None => authority.rfind(':'),
    };
    match port_at {
        Some(i) => (&authority[..i], Some(&authority[i + 1..])),
        None => (authority, None),
    }
}

/// An Origin (`scheme://host[:port]`) names the host and port of the Host header.
fn same_origin(origin: &str, host: &str) -> bool {
    let Some((scheme, authority)) = origin.split_once("://") else {
        return false;
    };
    let default_port = match scheme.to_ascii_lowercase().as_str() {
        "http" => "80",
        "https" => "443",
        _ => return false,
    };
    if authority.is_empty() || authority.contains(['/', '@', '?', '#']) {
        return false;
    }
    let (origin_host, origin_port) = split_authority(authority);
    let (host_host, host_port) = split_authority(host);
    origin_host.eq_ignore_ascii_case(host_host)
        && origin_port.unwrap_or(default_port) == host_port.unwrap_or(default_port)
}

/// `localhost` (and its subdomains), or a loopback address.
fn is_loopback_host(host: &str) -> bool {
    let (name, _) = split_authority(host);
    let name = name.trim_end_matches('.').to_ascii_lowercase();
    if name == "localhost" || name.ends_with(".localhost") {
        return true;
    }
    let bare = name.trim_start_matches('[').trim_end_matches(']');
    bare.parse::<std::net::IpAddr>()
        .is_ok_and(|ip| ip.is_loopback())
}

/// A fresh token: 128 random bits from the kernel, as hex.
pub fn generate_token() -> std::io::Result<String> {
    use std::io::Read;
    let mut bytes = [0u8; 16];
    std::fs::File::open("/dev/urandom")?.read_exact(&mut bytes)?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// Checks a token given by the user (file or environment).
pub fn validate_token(token: &str) -> Result<(), String> {
    if token.len() < MIN_TOKEN_LEN {
        return Err(format!(
            "the token has {} characters; it needs at least {MIN_TOKEN_LEN}",
            token.len()
        ));
    }
    if let Some(c) = token
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || "-._~".contains(*c)))
    {
        return Err(format!(
            "the token contains '{}': use letters, digits and -._~ (it travels in a header and a URL)",
            c.escape_default()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn secrets_match_only_when_equal_in_full() {
        assert!(same_secret(b"0123456789abcdef", b"0123456789abcdef"));
        assert!(!same_secret(b"0123456789abcdeF", b"0123456789abcdef"));
        assert!(!same_secret(b"0123456789abcde", b"0123456789abcdef"));
        assert!(!same_secret(b"", b"0123456789abcdef"));
    }

    #[test]
    fn an_origin_matches_its_own_host_and_port_only() {
        assert!(same_origin("http://127.0.0.1:8080", "127.0.0.1:8080"));
        assert!(same_origin("http://LocalHost:8080", "localhost:8080"));
        assert!(same_origin("http://[::1]:8080", "[::1]:8080"));
        assert!(same_origin("http://example.org", "example.org:80"));
        assert!(same_origin("https://example.org", "example.org"));
        assert!(!same_origin("http://127.0.0.1:8081", "127.0.0.1:8080"));
        assert!(!same_origin("http://127.0.0.1", "127.0.0.1:8080"));
        assert!(!same_origin("http://[::1]", "[::1]:8080"));
        assert!(!same_origin("null", "127.0.0.1:8080"));
        assert!(!same_origin("ws://127.0.0.1:8080", "127.0.0.1:8080"));
        assert!(!same_origin("http://u@127.0.0.1:8080", "127.0.0.1:8080"));
        assert!(!same_origin("http://127.0.0.1:8080/x", "127.0.0.1:8080"));
    }

    #[test]
    fn loopback_names_are_localhost_and_loopback_addresses() {
        for ok in [
            "127.0.0.1:8080",
            "127.1.2.3",
            "localhost:1",
            "a.localhost",
            "[::1]:80",
            "LOCALHOST.",
        ] {
            assert!(is_loopback_host(ok), "{ok}");
        }
        for bad in [
            "evil.example:8080",
            "10.0.0.1:8080",
            "localhost.evil.example",
            "[::2]:80",
            "",
        ] {
            assert!(!is_loopback_host(bad), "{bad}");
        }
    }

    #[test]
    fn user_tokens_must_be_long_and_url_safe() {
        assert!(validate_token("0123456789abcdef").is_ok());
        assert!(validate_token("short").is_err());
        assert!(validate_token("0123456789abcdef with space").is_err());
        assert!(validate_token("0123456789abcdef&x=1").is_err());
        let t = generate_token().unwrap();
        assert_eq!(t.len(), 32);
        assert!(validate_token(&t).is_ok());
        assert_ne!(t, generate_token().unwrap());
    }
}
