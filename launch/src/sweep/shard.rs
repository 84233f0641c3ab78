//! Which shard this process flies (docs/sweeps.md, 'On a cluster'): from
//! `--shard I/N`, else a Slurm job array, else a Kubernetes Indexed Job,
//! else all samples.

use anyhow::{Context, Result, bail};
use shared_types::sweep::Shard;

/// Parses `I/N` (0 <= I < N).
pub fn parse(text: &str) -> Result<Shard> {
    let (i, n) = text
        .split_once('/')
        .with_context(|| format!("--shard '{text}': expected I/N, e.g. 0/4"))?;
    let number = |s: &str, what: &str| {
        s.trim()
            .parse::<u32>()
            .with_context(|| format!("--shard '{text}': {what} '{s}' is not a whole number"))
    };
    shard(number(i, "I")?, number(n, "N")?, "--shard")
}

fn shard(index: u32, count: u32, origin: &str) -> Result<Shard> {
    if count == 0 || index >= count {
        bail!("{origin}: shard {index} of {count} does not exist (needs 0 <= I < N)");
    }
    Ok(Shard { index, count })
}

/// The shard from the flag, or from the environment a cluster scheduler
/// sets; `None`: every sample. `shards` is `--shards`, the count for a
/// Kubernetes Indexed Job (else `QUADMPC_SHARDS`).
pub fn resolve(
    flag: Option<&str>,
    shards: Option<u32>,
    env: impl Fn(&str) -> Option<String>,
) -> Result<Option<Shard>> {
    if let Some(text) = flag {
        return parse(text).map(Some);
    }
    if let Some(task) = env("SLURM_ARRAY_TASK_ID") {
        return slurm(&task, &env).map(Some);
    }
    if let Some(index) = env("JOB_COMPLETION_INDEX") {
        let index = number("JOB_COMPLETION_INDEX", &index)?;
        let count = match shards {
            Some(n) => n,
            None => number(
                "QUADMPC_SHARDS",
                &env("QUADMPC_SHARDS").context(
                    "JOB_COMPLETION_INDEX is set (a Kubernetes Indexed Job) but not the shard count: pass --shards or set QUADMPC_SHARDS to the Job's .spec.completions",
                )?,
            )?,
        };
        return shard(index, count, "JOB_COMPLETION_INDEX").map(Some);
    }
    Ok(None)
}

/// I = (ID − MIN) / STEP, N = COUNT; arrays that are not evenly stepped
/// from MIN (e.g. `--array=1,4,5`) have no shard numbering and are refused.
fn slurm(task: &str, env: &impl Fn(&str) -> Option<String>) -> Result<Shard> {
    let get = |key: &str| -> Result<u32> {
        let v = env(key).with_context(|| {
            format!("SLURM_ARRAY_TASK_ID is set but {key} is not: is this a Slurm job array?")
        })?;
        number(key, &v)
    };
    let id = number("SLURM_ARRAY_TASK_ID", task)?;
    let (min, max, count) = (
        get("SLURM_ARRAY_TASK_MIN")?,
        get("SLURM_ARRAY_TASK_MAX")?,
        get("SLURM_ARRAY_TASK_COUNT")?,
    );
    let step = env("SLURM_ARRAY_TASK_STEP")
        .map(|s| number("SLURM_ARRAY_TASK_STEP", &s))
        .transpose()?
        .unwrap_or(1);
    let evenly = step >= 1
        && count >= 1
        && u64::from(max) == u64::from(min) + u64::from(step) * (u64::from(count) - 1);
    if !evenly || id < min || (id - min) % step != 0 {
        bail!(
            "the Slurm array is not evenly stepped (task {id}, min {min}, max {max}, step {step}, count {count}): use --array=0-{}, or pass --shard I/N",
            count.saturating_sub(1)
        );
    }
    shard((id - min) / step, count, "SLURM_ARRAY_TASK_ID")
}

fn number(key: &str, value: &str) -> Result<u32> {
    value
        .trim()
        .parse()
        .with_context(|| format!("{key} = '{value}' is not a whole number"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let map: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| map.get(k).cloned()
    }

    #[test]
    fn the_flag_wins_and_is_checked() {
        let slurm = env(&[("SLURM_ARRAY_TASK_ID", "3")]);
        assert_eq!(
            resolve(Some("1/4"), None, &slurm).unwrap(),
            Some(Shard { index: 1, count: 4 })
        );
        for bad in ["4/4", "1", "a/2", "0/0", "-1/3"] {
            assert!(parse(bad).is_err(), "{bad}");
        }
        assert_eq!(resolve(None, None, env(&[])).unwrap(), None);
    }

    #[test]
    fn slurm_arrays_number_from_their_minimum_in_steps() {
        let array = |id: &str, step: Option<&str>| {
            let mut v = vec![
                ("SLURM_ARRAY_TASK_ID", id),
                ("SLURM_ARRAY_TASK_MIN", "10"),
                ("SLURM_ARRAY_TASK_MAX", "16"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ];
            v.extend(step.map(|s| ("SLURM_ARRAY_TASK_STEP", s)));
            resolve(None, None, env(&v))
        };
        assert_eq!(
            array("14", Some("2")).unwrap(),
            Some(Shard { index: 2, count: 4 })
        );
        assert_eq!(
            array("16", Some("2")).unwrap(),
            Some(Shard { index: 3, count: 4 })
        );
        // Step 1 with 4 tasks would end at 13, not 16: a list such as 10,11,12,16.
        let err = array("11", None).unwrap_err().to_string();
        assert!(err.contains("not evenly stepped"), "{err}");
        assert!(array("13", Some("2")).is_err(), "13 is not on the step");
    }

    #[test]
    fn kubernetes_indexed_jobs_need_the_count() {
        let k8s = env(&[("JOB_COMPLETION_INDEX", "2"), ("QUADMPC_SHARDS", "5")]);
        assert_eq!(
            resolve(None, None, &k8s).unwrap(),
            Some(Shard { index: 2, count: 5 })
        );
        assert_eq!(
            resolve(None, Some(3), &k8s).unwrap(),
            Some(Shard { index: 2, count: 3 })
        );
        let err = resolve(None, None, env(&[("JOB_COMPLETION_INDEX", "2")]))
            .unwrap_err()
            .to_string();
        assert!(err.contains("QUADMPC_SHARDS"), "{err}");
        assert!(resolve(None, Some(2), env(&[("JOB_COMPLETION_INDEX", "2")])).is_err());
    }
}
