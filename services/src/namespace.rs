//! One iceoryx2 namespace per flight: the `Config` every node of the flight
//! uses, and the removal of everything the namespace left in shared memory.
//!
//! A namespace is a short name (`[A-Za-z0-9_-]`, at most
//! [`MAX_NAMESPACE_LEN`] characters). Its iceoryx2 prefix is
//! [`shared_types::services::namespace_prefix`], and its file-based state
//! (node and service directories, event sockets) lives in its own root
//! directory under [`ROOT`], so parallel runs never see each other.

use anyhow::{Context, Result, bail};
use iceoryx2::prelude::*;
use shared_types::services::namespace_prefix;
use std::path::PathBuf;

/// Parent of every namespace's root directory. Fixed rather than `$TMPDIR`
/// (as iceoryx2's own default): event listeners are Unix sockets named
/// `ROOT/<namespace>/qmpc_<namespace>_<31-digit id>.event`, and a socket path
/// may not exceed 107 bytes.
pub const ROOT: &str = "/tmp/quadmpc-iox2";
/// Longest namespace whose socket paths fit:
/// `ROOT.len() + 2 × len + 45 ≤ 107`.
pub const MAX_NAMESPACE_LEN: usize = (107 - ROOT.len() - 45) / 2;
/// Where POSIX shared memory objects appear on Linux.
const SHM_DIR: &str = "/dev/shm";

/// Checks a namespace name; the error says what is wrong with it.
pub fn validate(namespace: &str) -> Result<()> {
    if namespace.is_empty() || namespace.len() > MAX_NAMESPACE_LEN {
        bail!(
            "namespace must be 1 to {MAX_NAMESPACE_LEN} characters (iceoryx2's socket paths must fit), got {} ('{namespace}')",
            namespace.len()
        );
    }
    if let Some(c) = namespace
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-'))
    {
        bail!("namespace '{namespace}' contains '{c}': use letters, digits, '_' and '-'");
    }
    Ok(())
}

/// Root directory of the namespace's file-based iceoryx2 state.
pub fn root_dir(namespace: &str) -> PathBuf {
    PathBuf::from(ROOT).join(namespace)
}

/// The iceoryx2 configuration of a namespace. Every node of a flight is
/// created with it (never the global default, which would also warn that
/// no config file was loaded).
pub fn config(namespace: &str) -> Result<Config> {
    validate(namespace)?;
    let mut config = Config::default();
    let prefix = namespace_prefix(namespace);
    config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|e| {
        anyhow::anyhow!("namespace prefix '{prefix}' is not a valid iceoryx2 file name: {e:?}")
    })?;
    let mut root = root_dir(namespace)
        .into_os_string()
        .into_string()
        .map_err(|p| anyhow::anyhow!("temp dir {p:?} is not UTF-8"))?;
    root.push('/');
    let root_path = Path::new(root.as_bytes())
        .map_err(|e| anyhow::anyhow!("iceoryx2 root path '{root}' is invalid: {e:?}"))?;
    config.global.set_root_path(&root_path);
    Ok(config)
}

/// Creates a node in the namespace. iceoryx2 removes the resources of dead
/// nodes of the namespace while creating it.
pub fn node(namespace: &str, name: &str) -> Result<Node<ipc::Service>> {
    let config = config(namespace)?;
    let node_name =
        NodeName::new(name).map_err(|e| anyhow::anyhow!("invalid node name '{name}': {e:?}"))?;
    NodeBuilder::new()
        .name(&node_name)
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .with_context(|| format!("cannot create iceoryx2 node '{name}' in namespace '{namespace}'"))
}

/// Nodes of the namespace whose process has died, and removes their resources.
/// Returns how many dead nodes were found.
pub fn cleanup_dead_nodes(namespace: &str) -> Result<usize> {
    let config = config(namespace)?;
    let mut dead = Vec::new();
    Node::<ipc::Service>::list(&config, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    })
    .with_context(|| format!("cannot list the iceoryx2 nodes of namespace '{namespace}'"))?;
    let found = dead.len();
    for view in dead {
        // A failed removal leaves the node for the next creator's cleanup.
        let _ = view.try_remove_stale_resources();
    }
    Ok(found)
}

/// Shared-memory objects and files the namespace has on the machine.
pub fn leftovers(namespace: &str) -> Vec<PathBuf> {
    let prefix = namespace_prefix(namespace);
    let mut found: Vec<PathBuf> = entries(std::path::Path::new(SHM_DIR))
        .filter(|(name, _)| name.starts_with(&prefix))
        .map(|(_, path)| path)
        .collect();
    let root = root_dir(namespace);
    if root.exists() {
        found.push(root);
    }
    found
}

/// Namespaces that have a root directory on the machine and whose name
/// starts with `start`.
pub fn existing(start: &str) -> Vec<String> {
    entries(std::path::Path::new(ROOT))
        .map(|(name, _)| name)
        .filter(|n| n.starts_with(start))
        .collect()
}

fn entries(dir: &std::path::Path) -> impl Iterator<Item = (String, PathBuf)> {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| (e.file_name().to_string_lossy().into_owned(), e.path()))
}

/// Removes every shared-memory object and file of the namespace. Only call it
/// when no process of the namespace is alive. Returns what was removed.
pub fn remove(namespace: &str) -> Result<Vec<PathBuf>> {
    validate(namespace)?;
    let found = leftovers(namespace);
    for path in &found {
        let result = if path.is_dir() {
            std::fs::remove_dir_all(path)
        } else {
            std::fs::remove_file(path)
        };
        match result {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e).with_context(|| format!("cannot remove {}", path.display())),
        }
    }
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_names() {
        assert!(validate("run-1_f0").is_ok());
        assert!(validate("").is_err());
        assert!(validate("a/b").unwrap_err().to_string().contains("'/'"));
        assert!(validate(&"x".repeat(MAX_NAMESPACE_LEN)).is_ok());
        assert!(validate(&"x".repeat(MAX_NAMESPACE_LEN + 1)).is_err());
    }

    #[test]
    fn config_carries_prefix_and_root() {
        let c = config("unit-ns").unwrap();
        assert_eq!(c.global.prefix.as_bytes(), b"qmpc_unit_ns_");
        let root = String::from_utf8(c.global.root_path().as_bytes().to_vec()).unwrap();
        assert_eq!(root, "/tmp/quadmpc-iox2/unit-ns/");
    }
}
