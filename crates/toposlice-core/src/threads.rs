//! Whether a kernel may spread its work over rayon's threads from the calling thread.
//!
//! A caller that already runs one kernel per core (the interpreter's block threads) marks its
//! threads serial: a kernel called there runs on that thread alone, rather than handing its
//! work to rayon's pool and waiting (on two cores, the pool's threads would only contend with
//! the other block thread).

use std::cell::Cell;

thread_local! {
    static SERIAL: Cell<bool> = const { Cell::new(false) };
}

/// Marks the calling thread serial (`true`) or not.
pub fn set_serial(on: bool) {
    SERIAL.with(|s| s.set(on));
}

/// Whether work started on this thread may use rayon's threads: the thread is not marked
/// serial and the pool has more than one thread.
pub fn parallel_here() -> bool {
    !SERIAL.with(Cell::get) && rayon::current_num_threads() > 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mark_is_per_thread() {
        set_serial(true);
        assert!(!parallel_here());
        let other = std::thread::spawn(|| !SERIAL.with(Cell::get)).join().unwrap();
        assert!(other);
        set_serial(false);
    }
}
