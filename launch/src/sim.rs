pub fn main(_s: Option<&std::path::Path>, _o: Option<&std::path::Path>, _only: Option<&str>) -> anyhow::Result<()> { anyhow::bail!("`quadmpc sim` is being built (issue #2)") }
