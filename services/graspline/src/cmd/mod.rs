pub mod eval;
pub mod sim;
pub mod tables;
