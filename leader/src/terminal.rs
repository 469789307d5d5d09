//! The operator's terminal in key-at-a-time mode: teleop keys act on press, without Enter and
//! without being echoed. Ctrl-C still interrupts (signals stay on), and the terminal's settings
//! are put back when the guard is dropped: on a normal exit, on Ctrl-C (the leader's loop ends
//! and unwinds) and on a panic.

use std::os::fd::RawFd;

/// Standard input, switched to key-at-a-time mode while this lives.
pub struct KeyTerminal {
    fd: RawFd,
    saved: libc::termios,
}

impl KeyTerminal {
    /// Switches `fd` to key-at-a-time mode; None when it is not a terminal (a pipe, a file),
    /// which is read as it comes.
    pub fn on(fd: RawFd) -> Option<Self> {
        // SAFETY: isatty/tcgetattr/tcsetattr on a descriptor we were given; `termios` is plain
        // data that tcgetattr fills.
        unsafe {
            if libc::isatty(fd) != 1 {
                return None;
            }
            let mut saved: libc::termios = std::mem::zeroed();
            if libc::tcgetattr(fd, &mut saved) != 0 {
                return None;
            }
            let mut raw = saved;
            raw.c_lflag &= !(libc::ICANON | libc::ECHO);
            raw.c_cc[libc::VMIN] = 1;
            raw.c_cc[libc::VTIME] = 0;
            if libc::tcsetattr(fd, libc::TCSANOW, &raw) != 0 {
                return None;
            }
            Some(Self { fd, saved })
        }
    }

    /// Standard input in key-at-a-time mode.
    pub fn stdin() -> Option<Self> {
        Self::on(libc::STDIN_FILENO)
    }
}

impl Drop for KeyTerminal {
    fn drop(&mut self) {
        // SAFETY: puts back the settings read from the same descriptor.
        unsafe {
            libc::tcsetattr(self.fd, libc::TCSANOW, &self.saved);
        }
    }
}
