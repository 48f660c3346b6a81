//! One module per subcommand of `oc`.

pub mod model;
pub mod solve;
