//! The memory tables of BENCHMARKS.md ("Online controller step", `core::mem::size_of`) and
//! docs/online.md ("Memory") are
//! asserted, not only printed: a change of the storage layout fails here and must update
//! the table.
use core::mem::size_of;
use netmpc_core::actuator::Actuator;
use netmpc_core::controller::Controller;
use netmpc_core::design::RobotDesign;
use netmpc_core::outcome::{ActuatorCounters, ControllerCounters};
use netmpc_core::sensor::Sensor;

const CONTROLLER_F64: usize = size_of::<Controller<f64, 5, 2, 16>>();
const CONTROLLER_F32: usize = size_of::<Controller<f32, 5, 2, 16>>();
const ROBOT_DESIGN_F64: usize = size_of::<RobotDesign<f64>>();
const ROBOT_DESIGN_F32: usize = size_of::<RobotDesign<f32>>();
const ACTUATOR_F64: usize = size_of::<Actuator<f64, 2>>();
const ACTUATOR_F32: usize = size_of::<Actuator<f32, 2>>();

#[test]
fn memory_table_of_benchmarks_holds() {
    let got = [
        ("controller f64", CONTROLLER_F64, 8_008),
        ("controller f32", CONTROLLER_F32, 4_272),
        ("RobotDesign f64", ROBOT_DESIGN_F64, 79_768),
        ("RobotDesign f32", ROBOT_DESIGN_F32, 39_936),
        ("actuator f64", ACTUATOR_F64, 280),
        ("actuator f32", ACTUATOR_F32, 256),
        // docs/online.md, "Memory"
        (
            "actuator buffer f64",
            Actuator::<f64, 2>::buffer_bytes(),
            32,
        ),
        (
            "actuator buffer f32",
            Actuator::<f32, 2>::buffer_bytes(),
            20,
        ),
        (
            "controller buffer f64",
            Controller::<f64, 5, 2, 16>::buffer_bytes(),
            80,
        ),
        (
            "controller buffer f32",
            Controller::<f32, 5, 2, 16>::buffer_bytes(),
            52,
        ),
        ("sensor f64", Sensor::<f64, 5>::state_bytes(), 32),
        ("sensor f32", Sensor::<f32, 5>::state_bytes(), 32),
        ("controller counters", size_of::<ControllerCounters>(), 408),
        ("actuator counters", size_of::<ActuatorCounters>(), 192),
        (
            "controller state_bytes f64",
            Controller::<f64, 5, 2, 16>::state_bytes(),
            CONTROLLER_F64,
        ),
        (
            "actuator state_bytes f64",
            Actuator::<f64, 2>::state_bytes(),
            ACTUATOR_F64,
        ),
    ];
    for (what, size, table) in got {
        eprintln!("{what}: size_of = {size} B, the table says {table} B");
    }
    for (what, size, table) in got {
        assert_eq!(
            size, table,
            "{what}: size_of = {size} B, the table says {table} B"
        );
    }
}

/// docs/online.md, "Memory": the countdown controller and the robot window sequence at
/// the capacities the roles use (`n <= 5`, `m <= 2`, `n (h + 1) <= 20`, `N + 1 <= 33`).
#[test]
fn window_memory_holds() {
    use netmpc_core::controller::window::WindowController;
    use netmpc_core::window::WindowDesign;
    let got = [
        (
            "window controller f64",
            WindowController::<f64, 5, 2>::state_bytes(),
            1_640,
        ),
        (
            "window controller f32",
            WindowController::<f32, 5, 2>::state_bytes(),
            1_256,
        ),
        (
            "window design f64",
            WindowDesign::<f64, 5, 2, 20, 33>::storage_bytes(),
            108_304,
        ),
        (
            "window design f32",
            WindowDesign::<f32, 5, 2, 20, 33>::storage_bytes(),
            54_176,
        ),
    ];
    for (what, value, want) in got {
        assert_eq!(
            value, want,
            "{what}: {value} bytes (docs/online.md, Memory)"
        );
    }
}
