//! Minimal Cortex-M4F firmware (docs/deploy.md, "Firmware under qemu"): the exported
//! robot controller (f32, hard float) through the C API of `netmpc-capi`, on the
//! recorded packet sequence of the export round-trip checks, embedded at build time.
//! Prints the same lines as the generated `example.c` (mode, t, branch, certified,
//! reasons, input bit patterns, command datagram) over semihosting, then a summary line
//! with the SysTick count of the steps, and exits through semihosting. A panic (none is
//! expected: nothing in the library panics) halts, through `netmpc-capi`'s `panic-halt`,
//! and the qemu timeout of scripts/test-firmware reports it.
#![no_std]
#![no_main]

use core::fmt::Write;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};
use netmpc_capi::design::{Scalar, NU};
use netmpc_capi::{
    netmpc_actuator_bytes, netmpc_controller_bytes, netmpc_controller_init,
    netmpc_controller_settings_default, netmpc_controller_step, netmpc_design_bytes, netmpc_init,
    ControllerResult, ControllerSettingsC, Datagram, Status, MAX_DATAGRAM,
};

static REPLAY: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/replay.bin"));

/// Largest number of datagrams in one sample of the replay file.
const MAX_ARRIVED: usize = 16;

/// SysTick (ARMv7-M system timer): reload, current value, control.
const SYST_CSR: *mut u32 = 0xE000_E010 as *mut u32;
const SYST_RVR: *mut u32 = 0xE000_E014 as *mut u32;
const SYST_CVR: *mut u32 = 0xE000_E018 as *mut u32;

/// Bytes of stack painted below the entry's stack pointer to measure the peak use.
const PAINT: usize = 256 * 1024;
const PATTERN: u32 = 0x5AFE_C0DE;

/// The stack pointer.
fn sp() -> usize {
    let sp: usize;
    // SAFETY: reads a register.
    unsafe { core::arch::asm!("mov {}, sp", out(reg) sp) };
    sp
}

/// Paints `PAINT` bytes below the current stack pointer (minus a margin for this call);
/// returns the painted top.
#[inline(never)]
fn paint_stack() -> usize {
    let top = (sp() - 256) & !3;
    let mut p = top - PAINT;
    while p < top {
        // SAFETY: unused stack below the live frames, inside RAM (4 MB, the stack starts
        // at its top and .bss, 44 kB, at its bottom).
        unsafe { (p as *mut u32).write_volatile(PATTERN) };
        p += 4;
    }
    top
}

/// Bytes of painted stack that were written since `paint_stack` (peak use below `top`).
fn stack_used(top: usize) -> usize {
    let mut p = top - PAINT;
    // SAFETY: the painted region, as above.
    while p < top && unsafe { (p as *const u32).read_volatile() } == PATTERN {
        p += 4;
    }
    top - p
}

/// SysTick ticks of `n` iterations of a two-instruction loop (`subs`, `bne`): with
/// `-icount shift=0`, the conversion from ticks to emulated instructions.
fn calibrate(n: u32) -> u32 {
    unsafe {
        SYST_CVR.write_volatile(0);
        let before = SYST_CVR.read_volatile();
        core::arch::asm!("1:", "subs {0}, #1", "bne 1b", inout(reg) n => _);
        let after = SYST_CVR.read_volatile();
        before.wrapping_sub(after) & 0x00FF_FFFF
    }
}

/// A line buffer written with `core::fmt` (no heap); overlong lines are cut and flagged.
struct Line {
    buf: [u8; 256],
    len: usize,
    cut: bool,
}

impl Write for Line {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        for b in s.bytes() {
            match self.buf.get_mut(self.len) {
                Some(slot) => {
                    *slot = b;
                    self.len += 1;
                }
                None => self.cut = true,
            }
        }
        Ok(())
    }
}

fn fail(what: &str) -> ! {
    if let Ok(mut e) = hio::hstderr() {
        let _ = writeln!(e, "firmware: {what}");
    }
    debug::exit(debug::EXIT_FAILURE);
    #[allow(clippy::empty_loop)]
    loop {}
}

fn u32_at(at: &mut usize) -> u32 {
    let Some(b) = REPLAY.get(*at..*at + 4) else {
        fail("replay file truncated")
    };
    *at += 4;
    u32::from_le_bytes([b[0], b[1], b[2], b[3]])
}

/// Runs the sequence once; returns (steps, SysTick ticks of all steps, largest).
fn replay(out: &mut hio::HostStream, mode: &str, compensation: u32) -> (u32, u64, u32) {
    let mut at = 0;
    if REPLAY.get(..4) != Some(b"NMRP") {
        fail("replay file: bad magic");
    }
    at += 4;
    if u32_at(&mut at) != 1 {
        fail("replay file: bad version");
    }
    let steps = u32_at(&mut at);
    let mut s: ControllerSettingsC = unsafe { core::mem::zeroed() };
    unsafe { netmpc_controller_settings_default(&mut s) };
    s.compensation = compensation;
    if unsafe { netmpc_controller_init(&s) } != Status::Ok as i32 {
        fail("netmpc_controller_init");
    }
    let (mut total, mut worst) = (0u64, 0u32);
    for t in 0..steps {
        let count = u32_at(&mut at) as usize;
        if count > MAX_ARRIVED {
            fail("replay file: too many datagrams in a sample");
        }
        let mut arrived = [Datagram {
            data: core::ptr::null(),
            len: 0,
        }; MAX_ARRIVED];
        for a in arrived.iter_mut().take(count) {
            let n = u32_at(&mut at) as usize;
            let Some(d) = REPLAY.get(at..at + n) else {
                fail("replay file truncated")
            };
            *a = Datagram {
                data: d.as_ptr(),
                len: n,
            };
            at += n;
        }
        let mut buf = [0u8; MAX_DATAGRAM];
        let mut r = ControllerResult {
            branch: 0,
            certified: 0,
            reasons: 0,
            has_command: 0,
            age: 0,
            issued_at: 0,
            socp_ran: 0,
            socp_solved: 0,
            socp_iterations: 0,
            reserved: 0,
            out_len: 0,
            u: [0.0 as Scalar; NU],
        };
        let (st, ticks) = unsafe {
            SYST_CVR.write_volatile(0);
            let before = SYST_CVR.read_volatile();
            let st = netmpc_controller_step(
                t,
                arrived.as_ptr(),
                count,
                buf.as_mut_ptr(),
                buf.len(),
                &mut r,
            );
            let after = SYST_CVR.read_volatile();
            (st, before.wrapping_sub(after) & 0x00FF_FFFF)
        };
        if st != Status::Ok as i32 {
            fail("netmpc_controller_step");
        }
        total += u64::from(ticks);
        worst = worst.max(ticks);
        let mut l = Line {
            buf: [0; 256],
            len: 0,
            cut: false,
        };
        let _ = write!(
            l,
            "{mode} {t} {} {} {:04x} ",
            r.branch, r.certified, r.reasons
        );
        if r.has_command == 1 {
            for (i, v) in r.u.iter().enumerate() {
                let _ = write!(l, "{}{:08x}", if i > 0 { "," } else { "" }, v.to_bits());
            }
        } else {
            let _ = l.write_str("-");
        }
        let _ = l.write_str(" ");
        if r.out_len == 0 {
            let _ = l.write_str("-");
        }
        for b in buf.iter().take(r.out_len) {
            let _ = write!(l, "{b:02x}");
        }
        let _ = l.write_str("\n");
        if l.cut {
            fail("line too long");
        }
        let _ = out.write_all(&l.buf[..l.len]);
    }
    (steps, total, worst)
}

#[entry]
fn main() -> ! {
    let Ok(mut out) = hio::hstdout() else {
        fail("no semihosting stdout")
    };
    // SysTick on the processor clock, free running over its 24 bits.
    unsafe {
        SYST_RVR.write_volatile(0x00FF_FFFF);
        SYST_CVR.write_volatile(0);
        SYST_CSR.write_volatile(0b101);
    }
    let top = paint_stack();
    let hash = netmpc_capi::design::CONTENT_HASH.as_bytes();
    let mut h = [0u8; 65];
    if hash.len() != 64 {
        fail("content hash");
    }
    h[..64].copy_from_slice(hash);
    if unsafe { netmpc_init(h.as_ptr().cast()) } != Status::Ok as i32 {
        fail("netmpc_init");
    }
    let init_stack = stack_used(top);
    let top = paint_stack();
    let (n1, t1, w1) = replay(&mut out, "none", 0);
    let (n2, t2, w2) = replay(&mut out, "predict", 1);
    let stack = stack_used(top);
    let cal = calibrate(1_000_000);
    let mut e = hio::hstderr().ok();
    if let Some(e) = e.as_mut() {
        let _ = writeln!(
            e,
            "firmware: steps {} systick_total {} systick_max {} calibration_2e6_insns {} stack_peak_init {} stack_peak_steps {} design_bytes {} controller_bytes {} actuator_bytes {}",
            n1 + n2,
            t1 + t2,
            w1.max(w2),
            cal,
            init_stack,
            stack,
            netmpc_design_bytes(),
            netmpc_controller_bytes(),
            netmpc_actuator_bytes()
        );
    }
    debug::exit(debug::EXIT_SUCCESS);
    #[allow(clippy::empty_loop)]
    loop {}
}
