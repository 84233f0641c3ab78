pub fn main(_s: Option<&std::path::Path>, _o: Option<&std::path::Path>) -> anyhow::Result<()> { anyhow::bail!("`quadmpc run` (process graph) is being built (issue #4)") }
