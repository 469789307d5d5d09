//! What the router's access control refused, made visible: Zenoh logs each decision of its ACL
//! at trace level only, so `pacc router` listens to exactly those events (whatever `RUST_LOG`
//! says), counts the refusals by identity, action and key, and logs each new kind once at warn
//! level and the totals when it stops.

use std::collections::BTreeMap;
use std::sync::{LazyLock, Mutex};
use tracing::field::{Field, Visit};
use tracing_subscriber::layer::Context;
use tracing_subscriber::Layer;

/// The module of Zenoh whose events are the ACL's decisions.
pub const ACL_TARGET: &str = "zenoh::net::routing::interceptor::access_control";

/// One decision of the ACL as Zenoh logs it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Decision {
    /// The session's Zenoh id.
    pub zid: String,
    /// The ACL subject it matched (absent in Zenoh's "cached result" lines).
    pub subject: Option<String>,
    /// What it tried, e.g. "Put (ingress)" or "Declare/Undeclare Liveliness Token (ingress)".
    pub action: String,
    /// The key expression.
    pub key: String,
    /// Refused (else allowed).
    pub refused: bool,
    /// Taken from the permissions cached for the key.
    pub cached: bool,
}

/// Parses Zenoh's `<zid> on <subject> is [un]authorized to <action> on <key>` and
/// `Using cached result: <zid> is [un]authorized to <action> on <key>`.
pub fn parse_decision(message: &str) -> Option<Decision> {
    let (who, what, refused) = match message.split_once(" is unauthorized to ") {
        Some((w, a)) => (w, a, true),
        None => {
            let (w, a) = message.split_once(" is authorized to ")?;
            (w, a, false)
        }
    };
    let (action, key) = what.rsplit_once(" on ")?;
    let (zid, subject, cached) = match who.strip_prefix("Using cached result: ") {
        Some(zid) => (zid, None, true),
        None => match who.split_once(" on ") {
            Some((zid, subject)) => (zid, Some(subject.trim().to_string()), false),
            None => (who, None, false),
        },
    };
    Some(Decision {
        zid: zid.trim().to_string(),
        subject,
        action: action.trim().to_string(),
        key: key.trim().to_string(),
        refused,
        cached,
    })
}

/// The key of Zenoh's `ACL (ingress|egress): caching permissions for `<key>` ...`: what
/// follows are the permissions of every action on that key being computed, not decisions.
pub fn parse_caching(message: &str) -> Option<&str> {
    let rest = message.split_once("caching permissions for `")?.1;
    Some(rest.split_once('`')?.0)
}

/// The actions Zenoh computes, for each direction, when it caches a key's permissions.
const CACHED_ACTIONS: [&str; 9] = [
    "Query",
    "Reply",
    "Put",
    "Delete",
    "Declare/Undeclare Subscriber",
    "Declare/Undeclare Queryable",
    "Declare/Undeclare Liveliness Token",
    "Liveliness Query",
    "Declare Liveliness Subscriber",
];

/// Whether `d` is one of the permissions computed while caching `key` (not a decision).
fn fills_cache(d: &Decision, key: Option<&str>) -> bool {
    let action = d
        .action
        .trim_end_matches(" (ingress)")
        .trim_end_matches(" (egress)");
    !d.cached && key == Some(d.key.as_str()) && CACHED_ACTIONS.contains(&action)
}

/// The identity in a subject's name: its certificate common name or user name, else the name.
pub fn identity(subject: &str) -> String {
    for tag in ["CertCommonName(", "Username("] {
        if let Some(rest) = subject.split_once(tag).map(|(_, r)| r) {
            if let Some((name, _)) = rest.split_once(')') {
                return name.to_string();
            }
        }
    }
    subject.to_string()
}

/// The refusals counted so far.
#[derive(Debug, Default)]
pub struct Refusals {
    /// Zenoh id → the identity it was last seen as.
    subjects: BTreeMap<String, String>,
    /// (subject or zid, action, key) → count.
    counts: BTreeMap<(String, String, String), u64>,
    /// Kinds not yet reported.
    fresh: Vec<(String, String, String)>,
    total: u64,
}

impl Refusals {
    /// Takes in one decision: counts it if it is a refusal, and remembers whom its session is.
    pub fn record(&mut self, r: Decision) {
        let who = match &r.subject {
            Some(s) => {
                let id = identity(s);
                self.subjects.insert(r.zid.clone(), id.clone());
                id
            }
            None => self.subjects.get(&r.zid).cloned().unwrap_or(r.zid),
        };
        if !r.refused {
            return;
        }
        let kind = (who, r.action, r.key);
        let n = self.counts.entry(kind.clone()).or_insert(0);
        if *n == 0 {
            self.fresh.push(kind);
        }
        *n += 1;
        self.total += 1;
    }

    /// The kinds of refusal seen since the last call: (who, action, key).
    pub fn take_fresh(&mut self) -> Vec<(String, String, String)> {
        std::mem::take(&mut self.fresh)
    }

    /// Every refusal so far.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// Counts by (who, action, key).
    pub fn counts(&self) -> &BTreeMap<(String, String, String), u64> {
        &self.counts
    }
}

/// This process's refusals, filled by [`RefusalLayer`].
pub static REFUSALS: LazyLock<Mutex<Refusals>> = LazyLock::new(Mutex::default);

/// A tracing layer that counts the ACL's refusals into [`REFUSALS`]; give it a filter that
/// passes [`ACL_TARGET`] at trace level (see [`layer`]).
pub struct RefusalLayer;

struct Message(String);

impl Visit for Message {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
}

thread_local! {
    /// The key whose permissions this thread is caching (see [`parse_caching`]).
    static CACHING: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
}

impl<S: tracing::Subscriber> Layer<S> for RefusalLayer {
    fn on_event(&self, event: &tracing::Event<'_>, _ctx: Context<'_, S>) {
        let mut m = Message(String::new());
        event.record(&mut m);
        // Most events are messages let through from the cache: no refusal, no subject.
        if m.0.starts_with("Using cached result: ") && !m.0.contains(" is unauthorized to ") {
            CACHING.with(|c| *c.borrow_mut() = None);
            return;
        }
        if let Some(key) = parse_caching(&m.0) {
            CACHING.with(|c| *c.borrow_mut() = Some(key.to_string()));
            return;
        }
        let Some(d) = parse_decision(&m.0) else {
            CACHING.with(|c| *c.borrow_mut() = None);
            return;
        };
        // The permissions of a key being cached are not decisions on a message, but they name
        // the session's subject.
        let filling = CACHING.with(|c| fills_cache(&d, c.borrow().as_deref()));
        if !filling {
            CACHING.with(|c| *c.borrow_mut() = None);
        }
        let mut r = REFUSALS.lock().unwrap_or_else(|e| e.into_inner());
        if filling {
            r.record(Decision {
                refused: false,
                ..d
            });
        } else {
            r.record(d);
        }
    }
}

/// The refusal counter with its filter: the ACL's events at every level, nothing else.
pub fn layer<S>() -> impl Layer<S> + Send + Sync
where
    S: tracing::Subscriber + for<'a> tracing_subscriber::registry::LookupSpan<'a>,
{
    RefusalLayer.with_filter(
        tracing_subscriber::filter::Targets::new().with_target(ACL_TARGET, tracing::Level::TRACE),
    )
}

/// Logs the kinds of refusal seen since the last call, one warn line each.
pub fn log_fresh() {
    let fresh = REFUSALS
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .take_fresh();
    for (who, action, key) in fresh {
        tracing::warn!(identity = %who, action = %action, key = %key, "access control refused");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zenoh_s_decision_lines_parse_and_refusals_count_under_the_identity() {
        let subject = "Interface(eth0)+CertCommonName(agent-1)+Transport(Tls)+5f3a";
        let first = parse_decision(&format!(
            "5f3a on {subject} is unauthorized to Put (ingress) on pacc/w/robot/0/command"
        ))
        .unwrap();
        assert_eq!(first.subject.as_deref(), Some(subject));
        assert_eq!((first.refused, first.cached), (true, false));
        assert_eq!(first.action, "Put (ingress)");
        assert_eq!(first.key, "pacc/w/robot/0/command");
        let cached = parse_decision(
            "Using cached result: 5f3a is unauthorized to Put (ingress) on pacc/w/robot/0/command",
        )
        .unwrap();
        assert_eq!((cached.zid.as_str(), cached.cached), ("5f3a", true));
        let allowed =
            parse_decision("5f3a on agent-1 is authorized to Put (ingress) on pacc/w/x").unwrap();
        assert!(!allowed.refused);
        assert_eq!(
            parse_caching("ACL (ingress): caching permissions for `pacc/w/x` ..."),
            Some("pacc/w/x")
        );
        assert_eq!(identity(subject), "agent-1");
        assert_eq!(identity("Username(sim)+x"), "sim");

        let mut r = Refusals::default();
        r.record(allowed);
        r.record(first);
        r.record(cached);
        assert_eq!(r.total(), 2);
        let put = (
            "agent-1".to_string(),
            "Put (ingress)".to_string(),
            "pacc/w/robot/0/command".to_string(),
        );
        assert_eq!(r.counts()[&put], 2);
        assert_eq!(r.take_fresh(), vec![put]);
        assert!(r.take_fresh().is_empty());
    }

    #[test]
    fn the_layer_counts_refusals_not_the_permissions_being_cached() {
        use tracing_subscriber::layer::SubscriberExt;
        const ACL: &str = "zenoh::net::routing::interceptor::access_control";
        let before = REFUSALS.lock().unwrap().total();
        let subscriber = tracing_subscriber::registry().with(layer());
        tracing::subscriber::with_default(subscriber, || {
            // Caching a key: every action's permission, refused or not, is no message refused.
            tracing::trace!(target: ACL, "ACL (ingress): caching permissions for `{}` ...", "k/0");
            for action in ["Query (ingress)", "Put (ingress)", "Delete (ingress)"] {
                tracing::trace!(target: ACL, "ab on CertCommonName(agent-9) is unauthorized to {} on {}", action, "k/0");
            }
            // The message itself, refused from the cache: counted, under the cached identity.
            tracing::trace!(target: ACL, "Using cached result: ab is unauthorized to Put (ingress) on k/0");
            // Declarations decided without a cache: counted, also right after a cache fill.
            tracing::trace!(target: ACL, "ACL (ingress): caching permissions for `{}` ...", "k/1");
            tracing::trace!(target: ACL, "ab on CertCommonName(agent-9) is unauthorized to Declare/Undeclare Subscriber (ingress) on k/1");
            tracing::trace!(target: ACL, "ab on CertCommonName(agent-9) is unauthorized to Declare Subscriber (ingress) on k/1");
            // Another module's line: ignored.
            tracing::trace!(target: "other", "ab on agent-9 is unauthorized to Put (ingress) on k/2");
        });
        let r = REFUSALS.lock().unwrap();
        assert_eq!(r.total(), before + 2);
        assert!(r
            .counts()
            .contains_key(&("agent-9".into(), "Put (ingress)".into(), "k/0".into())));
        assert!(r.counts().contains_key(&(
            "agent-9".into(),
            "Declare Subscriber (ingress)".into(),
            "k/1".into()
        )));
    }
}
