//! Who may do what on a bridged instance: Zenoh's access control, made
//! from rtik's own few words. Identities are the common names of the peers'
//! certificates (mutual TLS). Everything not allowed here is denied, by
//! each bridge on its own links:
//!
//! - the serving bridge takes targets only from a `drive` identity, and
//!   gives commands, status and the model only to `drive` and `watch` ones;
//! - the mirror takes commands, status and the model only from the one
//!   serving bridge it trusts, and gives its targets only to it.
//!
//! The rules name the remote side: Zenoh checks each message on the link
//! it comes in on (ingress) or goes out on (egress).

use serde_json::{json, Value};

use crate::key;
use crate::net::BridgeError;

/// The ACL of a serving bridge on `prefix`.
pub fn serve(prefix: &str, drive: &[String], watch: &[String]) -> Result<Value, BridgeError> {
    names("--allow-drive", drive)?;
    names("--allow-watch", watch)?;
    let (target, command, status, model) = keys(prefix);
    let rules = vec![
        // Drivers put targets in; this bridge's subscription goes out to
        // them so that they route their puts here.
        rule("targets_in", &["put"], "ingress", &[&target]),
        rule(
            "target_subscription_out",
            &["declare_subscriber"],
            "egress",
            &[&target],
        ),
        // What the arm does goes out to every allowed identity; their
        // subscriptions come in, and the model is asked and answered.
        rule("arm_out", &["put"], "egress", &[&command, &status, &model]),
        rule(
            "arm_subscriptions_in",
            &["declare_subscriber"],
            "ingress",
            &[&command, &status, &model],
        ),
        rule("model_asked", &["query"], "ingress", &[&model]),
        rule(
            "model_answered",
            &["reply", "declare_queryable"],
            "egress",
            &[&model],
        ),
        admin_space_declared(),
    ];
    let everyone: Vec<&String> = drive.iter().chain(watch).collect();
    let mut subjects = Vec::new();
    let mut policies = Vec::new();
    if !drive.is_empty() {
        subjects.push(json!({ "id": "drive", "cert_common_names": drive }));
        policies.push(json!({ "id": "drive", "subjects": ["drive"], "rules": ["targets_in", "target_subscription_out"] }));
    }
    if !everyone.is_empty() {
        subjects.push(json!({ "id": "watch", "cert_common_names": everyone }));
        policies.push(json!({
            "id": "watch",
            "subjects": ["watch"],
            "rules": ["arm_out", "arm_subscriptions_in", "model_asked", "model_answered", ADMIN_SPACE_DECLARED]
        }));
    }
    Ok(acl(rules, subjects, policies))
}

/// The ACL of a mirror of `prefix` that trusts only the serving bridge
/// `serving`.
pub fn mirror(prefix: &str, serving: &str) -> Result<Value, BridgeError> {
    names("--serving-bridge", &[serving.to_string()])?;
    let (target, command, status, model) = keys(prefix);
    let rules = vec![
        rule("arm_in", &["put"], "ingress", &[&command, &status, &model]),
        rule(
            "arm_subscriptions_out",
            &["declare_subscriber"],
            "egress",
            &[&command, &status, &model],
        ),
        rule("model_ask", &["query"], "egress", &[&model]),
        rule(
            "model_answer",
            &["reply", "declare_queryable"],
            "ingress",
            &[&model],
        ),
        rule("targets_out", &["put"], "egress", &[&target]),
        rule(
            "target_subscription_in",
            &["declare_subscriber"],
            "ingress",
            &[&target],
        ),
        admin_space_declared(),
    ];
    let ids: Vec<Value> = rules.iter().map(|r| r["id"].clone()).collect();
    let subjects = vec![json!({ "id": "serving", "cert_common_names": [serving] })];
    let policies = vec![json!({ "id": "serving", "subjects": ["serving"], "rules": ids })];
    Ok(acl(rules, subjects, policies))
}

/// A rule that allows `messages` on `keys` in one direction.
fn rule(id: &str, messages: &[&str], flow: &str, keys: &[&String]) -> Value {
    json!({ "id": id, "messages": messages, "flows": [flow], "permission": "allow", "key_exprs": keys })
}

const ADMIN_SPACE_DECLARED: &str = "admin_space_declared";

/// A bridge's admin space (`crate::peers` reads its own: a queryable, and
/// a subscriber on its `config/**`) is declared to and by the identities
/// it deals with, so that neither side counts it as refused on every
/// healthy link; asking it or putting to it stays denied, and is counted
/// as refused when a peer tries.
fn admin_space_declared() -> Value {
    json!({
        "id": ADMIN_SPACE_DECLARED,
        "messages": ["declare_queryable", "declare_subscriber"],
        "flows": ["egress", "ingress"],
        "permission": "allow",
        "key_exprs": ["@/**"],
    })
}

fn keys(prefix: &str) -> (String, String, String, String) {
    (
        key(prefix, "target"),
        key(prefix, "command"),
        key(prefix, "status"),
        key(prefix, "model"),
    )
}

fn acl(rules: Vec<Value>, subjects: Vec<Value>, policies: Vec<Value>) -> Value {
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    })
}

/// Identities are certificate common names: printable, no spaces at the
/// ends, not empty.
fn names(flag: &str, names: &[String]) -> Result<(), BridgeError> {
    for n in names {
        if n.is_empty() || n.trim() != n || n.chars().any(|c| c.is_control()) {
            return Err(BridgeError::Config(format!(
                "{flag} `{n}`: an identity is the common name (CN) of a peer's certificate, e.g. `operator`"
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy_rules(acl: &Value, subject: &str) -> Vec<String> {
        acl["policies"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["subjects"][0] == subject)
            .flat_map(|p| p["rules"].as_array().unwrap().iter())
            .map(|r| r.as_str().unwrap().to_string())
            .collect()
    }

    #[test]
    fn a_serving_bridge_takes_targets_only_from_drivers() {
        let acl = serve("rtik/arm", &["op".into()], &["dash".into()]).unwrap();
        assert_eq!(acl["default_permission"], "deny");
        assert_eq!(acl["subjects"][0]["cert_common_names"], json!(["op"]));
        assert_eq!(
            acl["subjects"][1]["cert_common_names"],
            json!(["op", "dash"])
        );
        assert_eq!(
            policy_rules(&acl, "drive"),
            ["targets_in", "target_subscription_out"]
        );
        let targets_in = &acl["rules"][0];
        assert_eq!(targets_in["key_exprs"], json!(["rtik/arm/target"]));
        assert_eq!(targets_in["flows"], json!(["ingress"]));
        assert!(!policy_rules(&acl, "watch").contains(&"targets_in".to_string()));
        // The admin space is declared, not answered.
        let admin = acl["rules"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| r["key_exprs"].as_array().unwrap().contains(&json!("@/**")))
            .collect::<Vec<_>>();
        assert_eq!(admin.len(), 1);
        assert_eq!(
            admin[0]["messages"],
            json!(["declare_queryable", "declare_subscriber"])
        );
        assert_eq!(admin[0]["flows"], json!(["egress", "ingress"]));
        // Nobody named: nobody allowed anything.
        let none = serve("rtik/arm", &[], &[]).unwrap();
        assert_eq!(none["policies"], json!([]));
    }

    #[test]
    fn a_mirror_takes_the_arm_only_from_its_serving_bridge() {
        let acl = mirror("rtik/arm", "serve-arm").unwrap();
        assert_eq!(
            acl["subjects"],
            json!([{ "id": "serving", "cert_common_names": ["serve-arm"] }])
        );
        assert_eq!(
            acl["rules"][0]["key_exprs"],
            json!(["rtik/arm/command", "rtik/arm/status", "rtik/arm/model"])
        );
        assert_eq!(policy_rules(&acl, "serving").len(), 7);
        let e = mirror("rtik/arm", " x").unwrap_err().to_string();
        assert!(e.contains("common name"), "{e}");
    }
}
