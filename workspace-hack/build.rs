// A build script makes cargo resolve this crate's build-dependencies, which unify the features
// of what build scripts and proc macros use.
fn main() {}
