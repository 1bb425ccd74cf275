//! The status every entry point returns (`netmpc_status` in the header): 0 is success,
//! every failure a specific code. The numbers are the header's `NETMPC_*` constants.

/// Outcome of one C API call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(i32)]
pub enum Status {
    Ok = 0,
    /// A required pointer is NULL.
    Null = 1,
    /// A buffer is too short, or a dimension is wrong.
    Length = 2,
    /// `netmpc_init` / `netmpc_*_init` was not called, or failed.
    NotInitialised = 3,
    /// Called while another call runs (interrupt or second thread).
    Busy = 4,
    /// The header and the library come from different exports.
    DesignHash = 5,
    /// The compiled-in design does not build.
    Design = 6,
    /// A settings field is out of range.
    Settings = 7,
    /// A state is not finite.
    Value = 8,
    /// A value does not fit the wire format.
    Encode = 9,
}

impl Status {
    /// Every status, in code order.
    pub const ALL: [Status; 10] = [
        Status::Ok,
        Status::Null,
        Status::Length,
        Status::NotInitialised,
        Status::Busy,
        Status::DesignHash,
        Status::Design,
        Status::Settings,
        Status::Value,
        Status::Encode,
    ];

    /// The code returned across the FFI.
    pub const fn code(self) -> i32 {
        self as i32
    }

    /// A NUL-terminated description (`netmpc_status_str`).
    pub const fn describe(self) -> &'static str {
        match self {
            Status::Ok => "ok\0",
            Status::Null => "a required pointer is NULL\0",
            Status::Length => "a buffer is too short or a dimension is wrong\0",
            Status::NotInitialised => "not initialised (call netmpc_init and the *_init)\0",
            Status::Busy => "called while another netmpc call runs\0",
            Status::DesignHash => "the header and the library come from different exports\0",
            Status::Design => "the compiled-in design does not build\0",
            Status::Settings => "a settings field is out of range\0",
            Status::Value => "a state value is not finite\0",
            Status::Encode => "a value does not fit the wire format\0",
        }
    }
}

/// `Ok(())` -> 0, `Err(s)` -> its code.
pub fn code(r: Result<(), Status>) -> i32 {
    match r {
        Ok(()) => Status::Ok.code(),
        Err(s) => s.code(),
    }
}
