//! Logging to stderr (stdout may carry the link). One line per event, prefixed with the
//! seconds since start and the level.

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::OnceLock;
use std::time::Instant;

/// Verbosity: 0 errors, 1 warnings, 2 info (default), 3 debug.
static LEVEL: AtomicU8 = AtomicU8::new(2);
static START: OnceLock<Instant> = OnceLock::new();

/// Sets the verbosity (see [`LEVEL`]'s levels).
pub fn set_level(level: u8) {
    LEVEL.store(level, Ordering::Relaxed);
    START.get_or_init(Instant::now);
}

/// True when messages of `level` are printed.
pub fn enabled(level: u8) -> bool {
    level <= LEVEL.load(Ordering::Relaxed)
}

/// Prints one line (use the macros).
pub fn line(level: u8, args: std::fmt::Arguments) {
    if enabled(level) {
        let t = START.get_or_init(Instant::now).elapsed().as_secs_f64();
        let tag = ["error", "warn", "info", "debug"][level.min(3) as usize];
        eprintln!("awda-run {t:9.3} {tag:5} {args}");
    }
}

/// Logs an error.
#[macro_export]
macro_rules! error { ($($a:tt)*) => { $crate::log::line(0, format_args!($($a)*)) } }
/// Logs a warning.
#[macro_export]
macro_rules! warn { ($($a:tt)*) => { $crate::log::line(1, format_args!($($a)*)) } }
/// Logs progress.
#[macro_export]
macro_rules! info { ($($a:tt)*) => { $crate::log::line(2, format_args!($($a)*)) } }
/// Logs detail (per step).
#[macro_export]
macro_rules! debug { ($($a:tt)*) => { $crate::log::line(3, format_args!($($a)*)) } }
