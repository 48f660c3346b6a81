//! One module per subcommand of `oc`.

pub mod bench;
pub mod model;
pub mod sim;
pub mod solve;
