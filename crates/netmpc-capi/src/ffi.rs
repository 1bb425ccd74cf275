//! The `#[repr(C)]` types of the header (`netmpc_design.h`, written by `netmpc export
//! --lang c`): same fields, same order. The C side sizes `u` with `NETMPC_NU` of the same
//! export; `netmpc_init` refuses a header of another export (content hash).
use crate::design::{Scalar, NU};
use crate::status::Status;
use netmpc_core::actuator::{ActuatorSettings, ApplyPolicy};
use netmpc_core::codec::ScalarWidth;
use netmpc_core::controller::{ControllerSettings, OlderArrivalPolicy};
use netmpc_core::predict::{Compensation, Delivery, PredictionSettings};

/// `netmpc_datagram`: `data[..len]`; `data` may be NULL only when `len == 0`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct Datagram {
    pub data: *const u8,
    pub len: usize,
}

/// A datagram whose pointer was checked (`data` non-NULL or `len == 0`): what the core's
/// `step_datagrams` reads through `AsRef<[u8]>`.
#[repr(transparent)]
pub(crate) struct Checked(Datagram);

impl Checked {
    /// Checks every entry of `d` and views the array as checked datagrams.
    pub(crate) fn all(d: &[Datagram]) -> Result<&[Checked], Status> {
        if d.iter().any(|g| g.data.is_null() && g.len != 0) {
            return Err(Status::Null);
        }
        // SAFETY: `Checked` is `repr(transparent)` over `Datagram`.
        Ok(unsafe { core::slice::from_raw_parts(d.as_ptr().cast::<Checked>(), d.len()) })
    }
}

impl AsRef<[u8]> for Checked {
    fn as_ref(&self) -> &[u8] {
        if self.0.len == 0 {
            return &[];
        }
        // SAFETY: checked non-NULL in `all`; the caller guarantees `data[..len]` is
        // readable for the duration of the call (the documented contract).
        unsafe { core::slice::from_raw_parts(self.0.data, self.0.len) }
    }
}

/// `netmpc_controller_settings`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ControllerSettingsC {
    pub compensation: u32,
    pub wire: u32,
    pub older_arrivals: u32,
    pub send_seq: u32,
    pub playback_delay: i64,
}

fn width(w: u32) -> Result<ScalarWidth, Status> {
    match w {
        0 => Ok(ScalarWidth::F32),
        1 => Ok(ScalarWidth::F64),
        _ => Err(Status::Settings),
    }
}

impl ControllerSettingsC {
    /// The core's defaults ([`ControllerSettings::default`]).
    pub fn defaults() -> Self {
        let d = ControllerSettings::<Scalar>::default();
        ControllerSettingsC {
            compensation: match d.compensation {
                Compensation::None => 0,
                Compensation::Predict => 1,
                // The countdown controller is not part of the C API.
                Compensation::Window => 2,
            },
            wire: match d.wire {
                ScalarWidth::F32 => 0,
                ScalarWidth::F64 => 1,
            },
            older_arrivals: match d.older_arrivals {
                OlderArrivalPolicy::Paper => 0,
                OlderArrivalPolicy::Ignore => 1,
            },
            send_seq: u32::from(d.send_seq),
            playback_delay: match d.prediction.delivery {
                Delivery::Playback(p) => i64::from(p),
                Delivery::LastSeen => -1,
            },
        }
    }

    /// The core settings: the defaults with these fields (every field checked).
    pub fn to_core(&self) -> Result<ControllerSettings<Scalar>, Status> {
        let compensation = match self.compensation {
            0 => Compensation::None,
            1 => Compensation::Predict,
            _ => return Err(Status::Settings),
        };
        let older = match self.older_arrivals {
            0 => OlderArrivalPolicy::Paper,
            1 => OlderArrivalPolicy::Ignore,
            _ => return Err(Status::Settings),
        };
        let send_seq = match self.send_seq {
            0 => false,
            1 => true,
            _ => return Err(Status::Settings),
        };
        let delivery = match self.playback_delay {
            -1 => Delivery::LastSeen,
            d => Delivery::Playback(u32::try_from(d).map_err(|_| Status::Settings)?),
        };
        let d = ControllerSettings::<Scalar>::default();
        let prediction: PredictionSettings = d.prediction.delivery(delivery);
        Ok(d.compensation(compensation)
            .wire(width(self.wire)?)
            .older_arrivals(older)
            .send_seq(send_seq)
            .prediction(prediction))
    }
}

/// `netmpc_controller_result`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerResult {
    pub branch: u32,
    pub certified: u32,
    pub reasons: u32,
    pub has_command: u32,
    pub age: u32,
    pub issued_at: u32,
    pub socp_ran: u32,
    pub socp_solved: u32,
    pub socp_iterations: u32,
    pub reserved: u32,
    pub out_len: usize,
    pub u: [Scalar; NU],
}

/// `netmpc_actuator_settings`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ActuatorSettingsC {
    pub apply: u32,
    pub reserved: u32,
    pub playback_delay: i64,
}

impl ActuatorSettingsC {
    /// The core's defaults ([`ActuatorSettings::default`]).
    pub fn defaults() -> Self {
        let d = ActuatorSettings::default();
        ActuatorSettingsC {
            apply: match d.apply {
                ApplyPolicy::Newest => 0,
                ApplyPolicy::Paper => 1,
            },
            reserved: 0,
            playback_delay: d.playback.map_or(-1, i64::from),
        }
    }

    /// The core settings (every field checked; the playback range by `Actuator::new`).
    pub fn to_core(&self) -> Result<ActuatorSettings, Status> {
        let apply = match self.apply {
            0 => ApplyPolicy::Newest,
            1 => ApplyPolicy::Paper,
            _ => return Err(Status::Settings),
        };
        let playback = match self.playback_delay {
            -1 => None,
            d => Some(u32::try_from(d).map_err(|_| Status::Settings)?),
        };
        Ok(ActuatorSettings::default().apply(apply).playback(playback))
    }
}

/// `netmpc_actuator_result`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ActuatorResult {
    pub branch: u32,
    pub stored: u32,
    pub has_applied_seq: u32,
    pub applied_seq: u32,
    pub received: u32,
    pub undecodable: u32,
}
