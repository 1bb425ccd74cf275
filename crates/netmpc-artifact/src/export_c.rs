//! `netmpc export --lang c`: the C side of an export (docs/deploy.md, "The C API").
//!
//! Next to the Rust constants ([`crate::export::rust_module`], which the `netmpc-capi`
//! staticlib compiles in), the C export writes `netmpc_design.h`: the design's dims and
//! network constants as macros, the scalar as `netmpc_real`, the content hash that
//! `netmpc_init` checks, and the prototypes of the C API (`export_c/api.h`); an example
//! program (`export_c/example.c`) that replays a recorded packet sequence through the
//! API; and a README with the build commands.
use crate::artifact::{DesignArtifact, FamilyId};
use crate::export::{ExportError, ExportPrecision};
use crate::model::InputSet;
use netmpc_core::codec::{MAX_HEADER_LEN, STAMP_LEN};
use std::fmt::Write as _;

/// The fixed part of the header: status codes, types and prototypes of the C API.
const API: &str = include_str!("export_c/api.h");

/// The generated example: replays a recorded packet sequence through the C API.
pub const EXAMPLE_C: &str = include_str!("export_c/example.c");

/// `v` as a C literal of the exported scalar (shortest round-trip digits, `f` suffix for
/// `float`), or an overflow error naming `what`.
fn c_literal(p: ExportPrecision, v: f64, what: &str) -> Result<String, ExportError> {
    let overflow = || ExportError::Overflow {
        what: what.into(),
        value: v,
        precision: p.name(),
    };
    let s = match p {
        ExportPrecision::F32 => {
            let x = v as f32;
            if !x.is_finite() {
                return Err(overflow());
            }
            format!("{x:?}")
        }
        ExportPrecision::F64 => {
            if !v.is_finite() {
                return Err(overflow());
            }
            format!("{v:?}")
        }
    };
    let s = if s.contains('.') || s.contains('e') {
        s
    } else {
        s + ".0"
    };
    Ok(match p {
        ExportPrecision::F32 => s + "f",
        ExportPrecision::F64 => s,
    })
}

/// `netmpc_design.h` for `a` in scalar `p`; `source` and `hash` name the artifact.
pub fn c_header(
    a: &DesignArtifact,
    p: ExportPrecision,
    source: &str,
    hash: &str,
) -> Result<String, ExportError> {
    let mdl = &a.model;
    let n = mdl.vertices.first().map_or(0, |v| v.phi.nrows());
    let m = mdl.vertices.first().map_or(0, |v| v.g.ncols());
    let l = mdl.vertices.len();
    if n == 0 || m == 0 || l == 0 {
        return Err(ExportError::Empty);
    }
    let ns = a.dd.len().max(a.iod.len()).max(1);
    let (ctype, bytes) = match p {
        ExportPrecision::F32 => ("float", 4),
        ExportPrecision::F64 => ("double", 8),
    };
    let mut o = String::new();
    let _ = write!(
        o,
        "/* NCS-MPC design exported by `netmpc export --lang c` from `{source}`
 * (content hash {hash}). Generated; do not edit.
 * Link libnetmpc_capi.a built from the design.rs of the same export (README.md beside
 * this file; docs/deploy.md, \"The C API\"). */
#ifndef NETMPC_DESIGN_H
#define NETMPC_DESIGN_H

#include <stddef.h>
#include <stdint.h>

/* What netmpc_init checks: the library was built from this export. */
#define NETMPC_DESIGN_HASH \"{hash}\"

/* The core scalar. */
typedef {ctype} netmpc_real;
#define NETMPC_PRECISION \"{prec}\"
#define NETMPC_REAL_BYTES {bytes}

/* States n, inputs m, vertices l, sets per family (capacity). */
#define NETMPC_NX {n}
#define NETMPC_NU {m}
#define NETMPC_NV {l}
#define NETMPC_NS {ns}
#define NETMPC_DD_SETS {dd}
#define NETMPC_IOD_SETS {iod}

/* Network constants (samples) and T_sup (family 0: DD, 1: IOD). */
#define NETMPC_TAU_MAX {tau_max}
#define NETMPC_MATI {mati}
#define NETMPC_TAU_C_MAX {tau_c_max}
#define NETMPC_T_SUP_FAMILY {tsf}
#define NETMPC_T_SUP_INDEX {tsi}

/* Largest datagram of this design (header with sequence, stamp, n or m values of 8
 * bytes; no MAC): a sufficient size for every out buffer. */
#define NETMPC_MAX_DATAGRAM {maxd}

",
        prec = p.name(),
        dd = a.dd.len(),
        iod = a.iod.len(),
        tau_max = a.tau_max,
        mati = mdl.network.mati,
        tau_c_max = mdl.network.tau_c_max,
        tsf = match a.t_sup.family {
            FamilyId::Dd => 0,
            FamilyId::Iod => 1,
        },
        tsi = a.t_sup.index,
        maxd = MAX_HEADER_LEN + STAMP_LEN + 8 * n.max(m),
    );
    match &mdl.input {
        InputSet::Box { u_max } => {
            let v: Result<Vec<_>, _> = u_max
                .iter()
                .enumerate()
                .map(|(k, v)| c_literal(p, *v, &format!("model.input.u_max[{k}]")))
                .collect();
            let _ = write!(
                o,
                "/* The input set U: the box |u_k| <= u_max[k]. */
#define NETMPC_INPUT_BOX 1
#define NETMPC_INPUT_U_MAX {{ {} }}

",
                v?.join(", ")
            );
        }
        InputSet::Ball { u_radius } => {
            let r = c_literal(p, *u_radius, "model.input.u_radius")?;
            let _ = write!(
                o,
                "/* The input set U: the ball ||u|| <= radius. */
#define NETMPC_INPUT_BOX 0
#define NETMPC_INPUT_RADIUS {r}

"
            );
        }
    }
    o.push_str(API);
    o.push_str("\n#endif /* NETMPC_DESIGN_H */\n");
    Ok(o)
}

/// `README.md` of a C export: what the files are and the build commands.
pub fn c_readme(source: &str, hash: &str, p: ExportPrecision) -> String {
    format!(
        "# netmpc C export of `{source}`

Content hash `{hash}`, scalar `{prec}`. Generated by `netmpc export --lang c`; see
docs/deploy.md, \"The C API\".

- `netmpc_design.h`: dims, constants and the C API (`netmpc_init`,
  `netmpc_controller_init`, `netmpc_controller_step`, `netmpc_actuator_*`,
  `netmpc_sensor_encode`).
- `design.rs`: the design data, compiled into the `netmpc-capi` staticlib.
- `example.c`: replays a recorded packet sequence through the API and prints every
  command as bit patterns.

Build the library for this design, then a program against it (from the netmpc checkout):

```sh
NETMPC_CAPI_DESIGN=$PWD/DIR/design.rs cargo build --release -p netmpc-capi
gcc -O2 -I DIR DIR/example.c target/release/libnetmpc_capi.a -lm -lpthread -ldl -o example
```

For a microcontroller, build `netmpc-capi` with `--no-default-features` for its target
(e.g. `--target thumbv7em-none-eabihf`) inside a firmware that provides the panic
handler (see `firmware/` in the repository).
",
        prec = p.name()
    )
}
