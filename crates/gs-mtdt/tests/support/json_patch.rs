//! Config overrides from an environment variable (parameter studies in the examples).

use serde::{de::DeserializeOwned, Serialize};

/// Merges `b` into `a`: objects key by key, anything else replaced.
fn merge(a: &mut serde_json::Value, b: &serde_json::Value) {
    if let (Some(ao), Some(bo)) = (a.as_object_mut(), b.as_object()) {
        for (k, v) in bo {
            merge(ao.entry(k.clone()).or_insert(serde_json::Value::Null), v);
        }
    } else {
        *a = b.clone();
    }
}

/// `cfg` with the JSON in environment variable `var` merged over it (unchanged when unset).
pub fn patched<T: Serialize + DeserializeOwned>(cfg: T, var: &str) -> T {
    let Ok(patch) = std::env::var(var) else {
        return cfg;
    };
    let mut v = serde_json::to_value(&cfg).expect("config as json");
    let p: serde_json::Value =
        serde_json::from_str(&patch).unwrap_or_else(|e| panic!("{var} is not json: {e}"));
    merge(&mut v, &p);
    serde_json::from_value(v).unwrap_or_else(|e| panic!("{var} does not fit the config: {e}"))
}
