//! What fjgen's integration tests share (`mod support;`): an independent
//! numerical CRBA/RNEA to check the symbolic dynamics against, and the one
//! seeded generator of test inputs. The root crate's tests and benchmarks
//! include single files of it by `#[path]`.

pub mod numeric;
pub mod rng;
