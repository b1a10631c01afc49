//! Who sent a command. A self-declared name (`sender=ID` in the attachment) keeps two honest
//! clients from mixing their commands, but any process that reaches the service can claim any
//! name. Zenoh tells a subscriber nothing of the transport a sample came in on; what it does
//! enforce is access control, per authenticated subject (a user name of its user/password
//! authentication, a TLS certificate's common name) and key expression. So an authenticated
//! sender is named by its key, `rcube/<name>/from/<principal>/<suffix>`, and the service runs
//! only with an access control that lets nobody but `<principal>` put or query under
//! `from/<principal>/`: a message on that key can then have come from no one else.

use serde_json::Value;
use zenoh::key_expr::keyexpr;
use zenoh::Config;

use crate::endpoint;

/// The chunk between the service's keys and a sender's principal.
pub const FROM: &str = "from";

/// How the service names the sender of a command.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Senders {
    /// By the name it gives (`sender=ID`), else its Zenoh session, else `anonymous`: this
    /// prevents accidents, it does not authenticate. Loopback only.
    #[default]
    Named,
    /// By the principal of its key (`from/<principal>/`), which access control binds to the
    /// transport's authenticated identity; commands on the plain keys are refused.
    Authenticated,
}

impl Senders {
    pub fn parse(s: &str) -> Result<Senders, String> {
        match s {
            "named" => Ok(Senders::Named),
            "authenticated" => Ok(Senders::Authenticated),
            _ => Err(format!("senders {s:?}: \"named\" or \"authenticated\"")),
        }
    }
}

/// A principal: 1 to 64 letters, digits and `_.-` (one chunk of a key, no wildcard).
pub fn check_principal(p: &str) -> Result<(), String> {
    let ok = !p.is_empty() && p.len() <= 64 && p.chars().all(|c| c.is_ascii_alphanumeric() || "_.-".contains(c));
    if ok {
        Ok(())
    } else {
        Err(format!("principal {:?}: use 1 to 64 letters, digits and _.-", p.chars().take(80).collect::<String>()))
    }
}

/// The key of `suffix` for the service `name` as `principal` sends it.
pub fn key_from(name: &str, principal: &str, suffix: &str) -> String {
    format!("rcube/{name}/{FROM}/{principal}/{suffix}")
}

/// The principal a key names, if it is `rcube/<name>/from/<principal>/<suffix>` with a valid
/// principal.
pub fn principal<'a>(key: &'a str, name: &str, suffix: &str) -> Option<&'a str> {
    let rest = key.strip_prefix("rcube/")?.strip_prefix(name)?.strip_prefix('/')?.strip_prefix(FROM)?.strip_prefix('/')?;
    let p = rest.strip_suffix(suffix)?.strip_suffix('/')?;
    check_principal(p).ok().map(|()| p)
}

fn json(c: &Config, key: &str) -> Value {
    c.get_json(key).ok().and_then(|s| serde_json::from_str(&s).ok()).unwrap_or(Value::Null)
}

fn strings(v: &Value) -> Vec<String> {
    v.as_array().map(|a| a.iter().filter_map(|s| s.as_str().map(str::to_string)).collect()).unwrap_or_default()
}

/// The Zenoh configuration `c` binds principals to authenticated identities for the service
/// `name` listening on `listen`, or why not:
/// - the transport authenticates its peers: a user/password dictionary, or TLS on every
///   endpoint listened on with client certificates (`enable_mtls`);
/// - access control is on, and denies what no rule allows;
/// - every rule that allows a put, delete or query coming in under `rcube/<name>/from/` names one
///   principal literally (no wildcard in its chunk), and each subject of each policy that
///   applies it has that principal among its user names or certificate common names.
pub fn check_config(c: &Config, name: &str, listen: &[String]) -> Result<(), String> {
    let usrpwd = !json(c, "transport/auth/usrpwd/dictionary_file").is_null();
    let mtls = json(c, "transport/link/tls/enable_mtls") == Value::Bool(true)
        && listen.iter().all(|e| endpoint::parse(e).is_ok_and(|ep| ep.scheme == "tls"));
    if !(usrpwd || mtls) {
        return Err("the transport authenticates nobody: give transport.auth.usrpwd.dictionary_file, \
                    or listen on tls/ endpoints only with transport.link.tls.enable_mtls = true"
            .into());
    }
    let acl = json(c, "access_control");
    if acl.get("enabled") != Some(&Value::Bool(true)) {
        return Err(
            "access_control.enabled is not true: without access control any authenticated peer can send as any principal".into(),
        );
    }
    if acl.get("default_permission").and_then(Value::as_str) != Some("deny") {
        return Err("access_control.default_permission must be \"deny\": what no rule allows is refused".into());
    }
    let from = format!("rcube/{name}/{FROM}/*/**");
    let from = keyexpr::new(&from).map_err(|e| e.to_string())?;
    let empty = Vec::new();
    let list = |k: &str| acl.get(k).and_then(Value::as_array).unwrap_or(&empty);
    let subject_names = |id: &str| -> Option<Vec<String>> {
        let s = list("subjects").iter().find(|s| s.get("id").and_then(Value::as_str) == Some(id))?;
        let mut n = s.get("usernames").map(strings).unwrap_or_default();
        n.extend(s.get("cert_common_names").map(strings).unwrap_or_default());
        Some(n)
    };
    for policy in list("policies") {
        let subjects = policy.get("subjects").map(strings).unwrap_or_default();
        for rule_id in policy.get("rules").map(strings).unwrap_or_default() {
            let Some(rule) = list("rules").iter().find(|r| r.get("id").and_then(Value::as_str) == Some(rule_id.as_str())) else {
                continue;
            };
            let allows = rule.get("permission").and_then(Value::as_str) == Some("allow");
            let messages = rule.get("messages").map(strings).unwrap_or_default();
            // (No flows: both ways, as Zenoh reads it.)
            let ingress = rule.get("flows").filter(|f| !f.is_null()).is_none_or(|f| strings(f).iter().any(|f| f == "ingress"));
            if !(allows && ingress && messages.iter().any(|m| ["put", "delete", "query"].contains(&m.as_str()))) {
                continue;
            }
            for ke in rule.get("key_exprs").map(strings).unwrap_or_default() {
                let Ok(k) = keyexpr::new(&ke) else { continue };
                if !k.intersects(from) {
                    continue;
                }
                // rcube/<name or *>/from/<principal>/...: the principal one literal chunk.
                let chunks: Vec<&str> = ke.split('/').collect();
                let literal = (chunks.len() >= 4 && chunks[0] == "rcube" && chunks[2] == FROM)
                    .then(|| chunks[3])
                    .filter(|p| check_principal(p).is_ok());
                let Some(p) = literal else {
                    return Err(format!(
                        "access_control rule {rule_id:?} allows {ke:?}, which reaches rcube/{name}/{FROM}/ without naming \
                         one principal: a subject it applies to could send as anyone"
                    ));
                };
                for s in &subjects {
                    let names = subject_names(s).unwrap_or_default();
                    if !names.iter().any(|n| n == p) {
                        return Err(format!(
                            "access_control rule {rule_id:?} lets subject {s:?} send as {p:?}, which is none of its \
                             usernames or cert_common_names ({names:?})"
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}
