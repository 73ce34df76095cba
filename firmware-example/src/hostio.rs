//! Host standard input and output over ARM semihosting (QEMU `-semihosting`),
//! and the exit code. On real hardware a debugger provides the same calls.

use cortex_m_semihosting::{debug, hio, nr, syscall};

use crate::protocol::{handle, REPLY};
use crate::text::Text;
use crate::Controller;

/// Longest protocol line (a step at 16 modules is 2 + 16 × 9 bytes).
pub const LINE: usize = 256;

/// Buffered reader of the host's standard input.
pub struct HostIn {
    fd: usize,
    buf: [u8; 128],
    len: usize,
    pos: usize,
}

/// Result of reading a line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Line {
    /// A line of this many bytes is in the buffer (without the newline).
    Ok(usize),
    /// The host closed its input.
    Eof,
    /// The line was longer than [`LINE`]; it was discarded.
    TooLong,
}

impl HostIn {
    /// Open the host console for reading (`:tt` in mode "r").
    pub fn open() -> Option<HostIn> {
        let name = b":tt\0";
        // SAFETY: SYS_OPEN takes a pointer to a NUL-terminated name that
        // lives across the call, a mode and the name's length without NUL.
        let fd = unsafe { syscall!(OPEN, name.as_ptr(), nr::open::R, name.len() - 1) } as isize;
        if fd < 0 {
            return None;
        }
        Some(HostIn {
            fd: fd as usize,
            buf: [0; 128],
            len: 0,
            pos: 0,
        })
    }

    fn fill(&mut self) -> bool {
        let cap = self.buf.len();
        // SAFETY: SYS_READ writes at most `cap` bytes into `buf`, which we
        // own mutably for the call; it returns the number of bytes NOT read.
        let not_read = unsafe { syscall!(READ, self.fd, self.buf.as_mut_ptr(), cap) };
        let read = cap.saturating_sub(not_read);
        self.len = read;
        self.pos = 0;
        read > 0
    }

    fn next_byte(&mut self) -> Option<u8> {
        if self.pos >= self.len && !self.fill() {
            return None;
        }
        let b = self.buf.get(self.pos).copied();
        self.pos += 1;
        b
    }

    /// Read one line into `line` (bytes before `\n`; a `\r` is dropped).
    pub fn read_line(&mut self, line: &mut [u8; LINE]) -> Line {
        let mut n = 0;
        let mut overflow = false;
        loop {
            match self.next_byte() {
                None => {
                    return if n == 0 && !overflow {
                        Line::Eof
                    } else if overflow {
                        Line::TooLong
                    } else {
                        Line::Ok(n)
                    }
                }
                Some(b'\n') => return if overflow { Line::TooLong } else { Line::Ok(n) },
                Some(b'\r') => {}
                Some(b) => match line.get_mut(n) {
                    Some(slot) => {
                        *slot = b;
                        n += 1;
                    }
                    None => overflow = true,
                },
            }
        }
    }
}

/// The host's standard output.
pub struct HostOut {
    stream: Option<hio::HostStream>,
}

impl HostOut {
    /// Open the host's standard output.
    pub fn open() -> HostOut {
        HostOut {
            stream: hio::hstdout().ok(),
        }
    }

    /// Write bytes (dropped if the host has no console).
    pub fn write(&mut self, bytes: &[u8]) {
        if let Some(s) = self.stream.as_mut() {
            let _ = s.write_all(bytes);
        }
    }
}

/// End the program with a status the host sees as QEMU's exit code.
pub fn exit(success: bool) -> ! {
    debug::exit(if success {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    // Semihosting exit does not return under QEMU; on hardware without a
    // debugger attached, park the core.
    loop {
        cortex_m::asm::wfi();
    }
}

/// A server binary's whole program: open the host console, say `READY`,
/// serve `controller` (with `law` for `G` steps, if the firmware has one)
/// until `Q` or end of input, and exit with the session's status.
pub fn run_server(mut controller: Controller, law: Option<&ncap_core::Steering>) -> ! {
    let mut out = HostOut::open();
    let Some(mut input) = HostIn::open() else {
        out.write(b"ERR no host input\n");
        exit(false)
    };
    out.write(b"READY\n");
    let clean = serve(&mut controller, law, &mut input, &mut out);
    exit(clean)
}

/// Serve requests from the host until `Q` or end of input, with the
/// steering law `law` for `G` steps if the firmware has one. Returns
/// whether the session ended cleanly.
pub fn serve(
    c: &mut Controller,
    law: Option<&ncap_core::Steering>,
    input: &mut HostIn,
    out: &mut HostOut,
) -> bool {
    let mut line = [0u8; LINE];
    loop {
        let mut reply = Text::<REPLY>::new();
        match input.read_line(&mut line) {
            Line::Eof => return true,
            Line::TooLong => {
                reply.str("ERR line-too-long");
            }
            Line::Ok(len) => {
                if handle(c, law, line.get(..len).unwrap_or(&[]), &mut reply).is_none() {
                    return true;
                }
            }
        }
        reply.newline();
        out.write(reply.as_bytes());
    }
}
