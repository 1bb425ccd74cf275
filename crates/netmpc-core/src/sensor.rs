//! SENSOR SIDE of the NCS-MPC-Algorithm (paper Section 4): **1.1** every sample `t`
//! send the packet `(x_p, t_x)` with `t_x = t`.
//!
//! ```ignore
//! let mut s = Sensor::<f64, 5>::new(5, EncodeOptions::default())?;
//! let len = s.measure_into(t, &x, &auth, &mut buf)?;   // datagram buf[..len]
//! ```
use crate::auth::Authenticator;
use crate::codec::{encode_measurement, EncodeError, EncodeOptions, Measurement, PacketError};
use core::marker::PhantomData;
use num_traits::Float;

/// Why the sensor could not produce a packet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SensorError {
    /// The state has the wrong length or a non-finite entry.
    Packet(PacketError),
    /// The encoder failed (buffer too small, value beyond the wire width...).
    Encode(EncodeError),
}

/// The NCS-MPC sensor: stamps each sample with its time.
#[derive(Clone, Copy, Debug)]
pub struct Sensor<T, const NX: usize> {
    n: usize,
    opts: EncodeOptions,
    sent: u64,
    _t: PhantomData<T>,
}

impl<T: Float, const NX: usize> Sensor<T, NX> {
    /// A sensor of `n` states (`1 <= n <= min(NX, 255)`), encoding with `opts`.
    pub fn new(n: usize, opts: EncodeOptions) -> Result<Self, SensorError> {
        if n == 0 || n > NX || n > 255 {
            return Err(SensorError::Packet(PacketError::DimensionOutOfRange));
        }
        Ok(Sensor {
            n,
            opts,
            sent: 0,
            _t: PhantomData,
        })
    }

    /// Step 1.1: the packet `(x_p, t_x = t)`. `x` must hold exactly `n` finite values.
    pub fn measure(&mut self, t: u32, x: &[T]) -> Result<Measurement<T, NX>, SensorError> {
        if x.len() != self.n {
            return Err(SensorError::Packet(PacketError::DimensionOutOfRange));
        }
        let m = Measurement::new(t, x).map_err(SensorError::Packet)?;
        self.sent += 1;
        Ok(m)
    }

    /// Step 1.1, encoded: writes the datagram into `out` and returns its length.
    pub fn measure_into<A: Authenticator + ?Sized>(
        &mut self,
        t: u32,
        x: &[T],
        auth: &A,
        out: &mut [u8],
    ) -> Result<usize, SensorError> {
        self.measure_applied_into(t, x, None, auth, out)
    }

    /// [`Sensor::measure_into`] with the applied-input report of delay compensation: the
    /// issue time of the command the actuator applied in the previous sample
    /// ([`Measurement::applied`]; 32 bits in the header).
    pub fn measure_applied_into<A: Authenticator + ?Sized>(
        &mut self,
        t: u32,
        x: &[T],
        applied: Option<u32>,
        auth: &A,
        out: &mut [u8],
    ) -> Result<usize, SensorError> {
        if x.len() != self.n {
            return Err(SensorError::Packet(PacketError::DimensionOutOfRange));
        }
        let m = Measurement::<T, NX>::new(t, x)
            .map_err(SensorError::Packet)?
            .with_applied(applied);
        let len = encode_measurement(&m, &self.opts, auth, out).map_err(SensorError::Encode)?;
        self.sent += 1;
        Ok(len)
    }

    /// Number of states.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Packets produced so far.
    pub fn sent(&self) -> u64 {
        self.sent
    }

    /// Bytes of the sensor state.
    pub const fn state_bytes() -> usize {
        core::mem::size_of::<Self>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::auth::NoAuth;
    use crate::codec::{decode, Expect, Packet};

    #[test]
    fn stamps_with_the_sample_time() {
        let mut s = Sensor::<f64, 5>::new(3, EncodeOptions::default()).unwrap();
        let m = s.measure(42, &[1.0, 2.0, 3.0]).unwrap();
        assert_eq!(m.stamp, 42);
        assert_eq!(m.x(), &[1.0, 2.0, 3.0]);
        let mut buf = [0u8; 64];
        let len = s
            .measure_into(43, &[1.0, 2.0, 3.0], &NoAuth, &mut buf)
            .unwrap();
        let p: Packet<f64, 5, 2> = decode(&buf[..len], &Expect::measurement(3), &NoAuth).unwrap();
        match p {
            Packet::Measurement(m) => assert_eq!(m.stamp, 43),
            _ => panic!("wrong kind"),
        }
        assert_eq!(s.sent(), 2);
        assert!(s.measure(1, &[1.0, 2.0]).is_err());
        assert!(s.measure(1, &[1.0, f64::NAN, 2.0]).is_err());
        assert!(Sensor::<f64, 5>::new(6, EncodeOptions::default()).is_err());
    }
}
