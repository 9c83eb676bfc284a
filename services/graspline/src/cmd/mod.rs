pub mod bench;
pub mod chaos;
pub mod detect_eval;
pub mod eval;
pub mod reliability;
pub mod run;
pub mod sim;
pub mod tables;
