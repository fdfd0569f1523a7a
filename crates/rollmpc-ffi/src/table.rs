//! The one table of the FMU's variables (docs/integration.md): inputs, outputs and every field
//! of `VehicleParams`, `MpcTuning` and `EstimatorTuning` as a parameter named `vehicle.<field>`,
//! `mpc.<field>`, `estimator.<field>` — the tables and keys of a vehicle file (`rollmpc.files`),
//! so one name means one thing in the TOML file, the FMU and the Python dataclasses (a plain
//! `min_speed` would be ambiguous: the MPC and the estimator each have one). The binary reads its
//! start values from `resources/rollmpc_parameters.txt`; `modelDescription.xml` and that file are
//! both written from this table (`model_description`, `resource_text`), so they cannot disagree.

use rollcore::{Actuators, EstimatorTuning, MpcTuning, RiConstraint, RiOutput, SolverKind, TyreModel, VehicleParams};

/// Everything an FMU instance is parameterised by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    pub vehicle: VehicleParams,
    pub mpc: MpcTuning,
    pub estimator: EstimatorTuning,
}

impl Default for Params {
    /// The paper's simulation presets (Table 1, Table 2).
    fn default() -> Self {
        Self {
            vehicle: VehicleParams::paper_equinox(),
            mpc: MpcTuning::paper_simulation(),
            estimator: EstimatorTuning::paper_simulation(),
        }
    }
}

/// A Real parameter: name, unit (a key of `UNITS`, "" for none), description, access.
pub struct RealParam {
    pub name: &'static str,
    pub unit: &'static str,
    pub description: &'static str,
    access: RealAccess,
}

/// Where a Real parameter lives: a field of `VehicleParams` by its schema
/// (`VehicleParams::FIELDS`, one list for every interface), or a field the table names itself.
#[derive(Clone, Copy)]
enum RealAccess {
    Vehicle(&'static rollcore::RealField<VehicleParams>),
    Own(fn(&Params) -> f64, fn(&mut Params, f64)),
}

impl RealParam {
    pub fn get(&self, p: &Params) -> f64 {
        match self.access {
            RealAccess::Vehicle(f) => (f.get)(&p.vehicle),
            RealAccess::Own(get, _) => get(p),
        }
    }

    pub fn set(&self, p: &mut Params, x: f64) {
        match self.access {
            RealAccess::Vehicle(f) => (f.set)(&mut p.vehicle, x),
            RealAccess::Own(_, set) => set(p, x),
        }
    }
}

/// An Integer parameter (counts): set refuses negative values, validation checks the rest.
pub struct IntParam {
    pub name: &'static str,
    pub description: &'static str,
    pub get: fn(&Params) -> i64,
    pub set: fn(&mut Params, u32),
}

pub struct BoolParam {
    pub name: &'static str,
    pub description: &'static str,
    pub get: fn(&Params) -> bool,
    pub set: fn(&mut Params, bool),
}

/// A String parameter naming one of a few choices (the Python API's strings).
pub struct StrParam {
    pub name: &'static str,
    pub description: &'static str,
    pub choices: &'static [&'static str],
    pub get: fn(&Params) -> &'static str,
    /// None: not one of `choices`.
    pub set: fn(&mut Params, &str) -> Option<()>,
}

macro_rules! real {
    ($g:ident . $f:ident, $unit:expr, $desc:expr) => {
        RealParam {
            name: concat!(stringify!($g), ".", stringify!($f)),
            unit: $unit,
            description: $desc,
            access: RealAccess::Own(|p: &Params| p.$g.$f, |p: &mut Params, x: f64| p.$g.$f = x),
        }
    };
}

macro_rules! int {
    ($g:ident . $f:ident, $desc:expr) => {
        IntParam {
            name: concat!(stringify!($g), ".", stringify!($f)),
            description: $desc,
            get: |p: &Params| p.$g.$f as i64,
            set: |p: &mut Params, x: u32| p.$g.$f = x as _,
        }
    };
}

macro_rules! boolean {
    ($g:ident . $f:ident, $desc:expr) => {
        BoolParam {
            name: concat!(stringify!($g), ".", stringify!($f)),
            description: $desc,
            get: |p: &Params| p.$g.$f,
            set: |p: &mut Params, x: bool| p.$g.$f = x,
        }
    };
}

macro_rules! choice {
    ($g:ident . $f:ident, $ty:ident, [$($c:expr),+], $desc:expr) => {
        StrParam {
            name: concat!(stringify!($g), ".", stringify!($f)),
            description: $desc,
            choices: &[$($c),+],
            get: |p: &Params| p.$g.$f.as_str(),
            set: |p: &mut Params, s: &str| $ty::parse(s).map(|v| p.$g.$f = v),
        }
    };
}

/// The MPC's and the estimator's Real parameters; `real_params` puts the vehicle's before them.
static OWN_REAL_PARAMS: &[RealParam] = &[
    real!(mpc.ts, "s", "controller sample time T_s"),
    real!(mpc.ri_max, "", "soft bound on |RI| (eq. 20)"),
    real!(mpc.r_t, "", "weight on (T - T_drv)^2 [1/(N.m)^2]"),
    real!(mpc.r1_eps, "", "linear slack weight"),
    real!(mpc.r2_eps, "", "quadratic slack weight"),
    real!(mpc.t_t, "", "weight on (T - T_prev)^2 [1/(N.m)^2]"),
    real!(mpc.t_eps, "", "weight on (eps - eps_prev)^2"),
    real!(mpc.min_speed, "m/s", "below this speed the controller is inactive"),
    real!(mpc.slack_max, "", "upper bound on the slack"),
    real!(mpc.friction_limit, "", "optional slip-angle clamp (0: off)"),
    real!(mpc.mu, "", "road peak friction of the brush tyre model"),
    real!(mpc.steer_preview, "s", "fading time of the driver's steer preview (0: off)"),
    real!(mpc.friction_share_front, "", "share of a front wheel's friction the torques may use (0: no cap)"),
    real!(mpc.friction_share_rear, "", "share of a rear wheel's friction the torques may use (0: no cap)"),
    real!(estimator.f1, "1/s", "filter coefficient f1"),
    real!(estimator.f2, "1/s", "filter coefficient f2"),
    real!(estimator.eta1, "1/s", "observer gain eta1"),
    real!(estimator.eta2, "1/s", "observer gain eta2"),
    real!(estimator.gamma_u, "", "upper bound of the roll-dynamics weight"),
    real!(estimator.gamma_l, "", "lower bound of the roll-dynamics weight"),
    real!(estimator.xi, "", "transition rate of the weight with the variance of |a_y| [s4/m2]"),
    real!(estimator.imu_height, "m", "accelerometer height above the roll axis"),
    real!(estimator.imu_x, "m", "accelerometer distance ahead of the C.G."),
    real!(estimator.min_speed, "m/s", "below this speed the estimator uses eq. 3 alone"),
];

/// Every Real parameter: `vehicle.<field>` for each field of `VehicleParams::FIELDS` (in its
/// order), then the MPC's and the estimator's.
pub fn real_params() -> &'static [RealParam] {
    static ALL: std::sync::OnceLock<Vec<RealParam>> = std::sync::OnceLock::new();
    ALL.get_or_init(|| {
        VehicleParams::FIELDS
            .iter()
            .map(|f| RealParam {
                name: Box::leak(format!("vehicle.{}", f.name).into_boxed_str()),
                unit: f.unit,
                description: f.description,
                access: RealAccess::Vehicle(f),
            })
            .chain(OWN_REAL_PARAMS.iter().map(|r| RealParam { name: r.name, unit: r.unit, description: r.description, access: r.access }))
            .collect()
    })
}

pub static INT_PARAMS: &[IntParam] = &[
    int!(mpc.n_p, "prediction horizon [steps]"),
    int!(mpc.n_c, "control window [steps]"),
    int!(mpc.max_iter, "iteration cap of the QP solver"),
    int!(estimator.n_a, "window of the moving variance of |a_y| [samples]"),
];

pub static BOOL_PARAMS: &[BoolParam] = &[
    boolean!(mpc.estimate_friction, "estimate the peak friction online from a_y"),
    boolean!(mpc.roll_coupling, "couple the lateral and roll equations in the model"),
];

pub static STR_PARAMS: &[StrParam] = &[
    choice!(mpc.solver, SolverKind, ["dense", "clarabel", "active_set"], "QP solver"),
    choice!(mpc.tyre_model, TyreModel, ["linear", "brush"], "lateral tyre of the prediction model"),
    choice!(mpc.ri_constraint, RiConstraint, ["car", "axle"], "what eq. 20 bounds"),
    choice!(mpc.ri_output, RiOutput, ["eq16", "suspension", "load_transfer"], "the model's RI output"),
    choice!(mpc.actuators, Actuators, ["in_wheel_awd", "in_wheel_awd_brakes", "brakes", "rear_tv", "front_motor", "rear_motor"], "actuator layout"),
];

/// Real inputs, value references 0..12 in this order.
pub static INPUTS: &[(&str, &str, &str)] = &[
    ("u", "m/s", "longitudinal speed"),
    ("v", "m/s", "lateral speed"),
    ("yaw_rate", "rad/s", "measured yaw rate"),
    ("roll_rate", "rad/s", "measured roll rate"),
    ("a_y", "m/s2", "measured lateral acceleration (accelerometer, with g.sin(roll))"),
    ("u_dot", "m/s2", "longitudinal acceleration du/dt"),
    ("v_dot", "m/s2", "lateral acceleration dv/dt"),
    ("steer", "rad", "front road-wheel steer angle"),
    ("driver_torque_fl", "N.m", "driver's wheel torque, front left"),
    ("driver_torque_fr", "N.m", "driver's wheel torque, front right"),
    ("driver_torque_rl", "N.m", "driver's wheel torque, rear left"),
    ("driver_torque_rr", "N.m", "driver's wheel torque, rear right"),
];
pub const IN_U: usize = 0;
pub const IN_V: usize = 1;
pub const IN_YAW_RATE: usize = 2;
pub const IN_ROLL_RATE: usize = 3;
pub const IN_A_Y: usize = 4;
pub const IN_U_DOT: usize = 5;
pub const IN_V_DOT: usize = 6;
pub const IN_STEER: usize = 7;
pub const IN_DRIVER_TORQUE: usize = 8;

/// Real outputs, value references 100..113 in this order; `variability` "continuous" for the
/// estimate (it changes every step), "discrete" for what changes at MPC samples.
pub static REAL_OUTPUTS: &[(&str, &str, &str, &str)] = &[
    ("torque_fl", "N.m", "discrete", "wheel torque to apply, front left"),
    ("torque_fr", "N.m", "discrete", "wheel torque to apply, front right"),
    ("torque_rl", "N.m", "discrete", "wheel torque to apply, rear left"),
    ("torque_rr", "N.m", "discrete", "wheel torque to apply, rear right"),
    ("torque_adjustment_fl", "N.m", "discrete", "torque minus driver torque (eq. 24), front left"),
    ("torque_adjustment_fr", "N.m", "discrete", "torque minus driver torque (eq. 24), front right"),
    ("torque_adjustment_rl", "N.m", "discrete", "torque minus driver torque (eq. 24), rear left"),
    ("torque_adjustment_rr", "N.m", "discrete", "torque minus driver torque (eq. 24), rear right"),
    ("roll_estimate", "rad", "continuous", "roll-angle estimate"),
    ("ri_predicted", "", "discrete", "RI predicted one sample ahead (y_1)"),
    ("ri_predicted_peak", "", "discrete", "largest |RI| predicted over the horizon"),
    ("slack", "", "discrete", "slack of the RI bound, first move"),
    ("solve_time_s", "s", "discrete", "wall time of the last MPC step"),
    ("v_hat", "m/s", "continuous", "lateral velocity observed between the GPS/INS samples (v-hat)"),
];
pub const OUT_TORQUE: usize = 0;
pub const OUT_ADJUSTMENT: usize = 4;
pub const OUT_ROLL: usize = 8;
pub const OUT_RI: usize = 9;
pub const OUT_RI_PEAK: usize = 10;
pub const OUT_SLACK: usize = 11;
pub const OUT_SOLVE_TIME: usize = 12;
pub const OUT_V_HAT: usize = 13;

/// Integer outputs, value references 200.. in this order.
pub static INT_OUTPUTS: &[(&str, &str)] = &[
    ("status", "0 solved, 1 almost_solved, 2 solved_by_clarabel, 3 inactive, 4 degraded (an input was unusable and replaced), 5 failed (driver torque applied)"),
    ("estimator_degraded", "bits of the estimator's replaced signals: 1 dt, 2 gps (u, v, u_dot, v_dot), 4 yaw_rate, 8 a_y, 16 roll_rate, 32 low speed"),
    ("iterations", "QP iterations of the last MPC step"),
];
pub const OUT_STATUS: usize = 0;
pub const OUT_EST_DEGRADED: usize = 1;
pub const OUT_ITERATIONS: usize = 2;

pub const VR_INPUT: u32 = 0;
pub const VR_REAL_OUTPUT: u32 = 100;
pub const VR_INT_OUTPUT: u32 = 200;
pub const VR_REAL_PARAM: u32 = 1000;
pub const VR_INT_PARAM: u32 = 2000;
pub const VR_BOOL_PARAM: u32 = 3000;
pub const VR_STR_PARAM: u32 = 4000;

/// What a value reference points at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Var {
    Input(usize),
    RealOutput(usize),
    IntOutput(usize),
    RealParam(usize),
    IntParam(usize),
    BoolParam(usize),
    StrParam(usize),
}

impl Var {
    pub fn from_vr(vr: u32) -> Option<Var> {
        let within = |base: u32, n: usize| (vr >= base && ((vr - base) as usize) < n).then(|| (vr - base) as usize);
        within(VR_INPUT, INPUTS.len())
            .map(Var::Input)
            .or_else(|| within(VR_REAL_OUTPUT, REAL_OUTPUTS.len()).map(Var::RealOutput))
            .or_else(|| within(VR_INT_OUTPUT, INT_OUTPUTS.len()).map(Var::IntOutput))
            .or_else(|| within(VR_REAL_PARAM, real_params().len()).map(Var::RealParam))
            .or_else(|| within(VR_INT_PARAM, INT_PARAMS.len()).map(Var::IntParam))
            .or_else(|| within(VR_BOOL_PARAM, BOOL_PARAMS.len()).map(Var::BoolParam))
            .or_else(|| within(VR_STR_PARAM, STR_PARAMS.len()).map(Var::StrParam))
    }
}

/// SI units of the table with their base-unit exponents (kg, m, s, rad), for <UnitDefinitions>.
pub static UNITS: &[(&str, [i32; 4])] = &[
    ("kg", [1, 0, 0, 0]),
    ("m", [0, 1, 0, 0]),
    ("s", [0, 0, 1, 0]),
    ("rad", [0, 0, 0, 1]),
    ("1/s", [0, 0, -1, 0]),
    ("m/s", [0, 1, -1, 0]),
    ("m/s2", [0, 1, -2, 0]),
    ("rad/s", [0, 0, -1, 1]),
    ("N.m", [1, 2, -2, 0]),
    ("N/rad", [1, 1, -2, -1]),
    ("N.m/rad", [1, 2, -2, -1]),
    ("N.m.s/rad", [1, 2, -1, -1]),
    ("kg.m2", [1, 2, 0, 0]),
];

/// Name of the resource file the binary reads its start values from.
pub const RESOURCE_FILE: &str = "rollmpc_parameters.txt";
/// modelIdentifier: the binary is binaries/<platform>/rollmpc.so.
pub const MODEL_IDENTIFIER: &str = "rollmpc";

/// A real as the resource file and the XML write it: the shortest text that reads back to the
/// same bits.
fn real_text(x: f64) -> String {
    format!("{x:?}")
}

/// The resource file: `guid = ...` then one `name = value` line per parameter.
pub fn resource_text(p: &Params, guid: &str) -> String {
    let mut s = format!("# rollmpc FMU start values (written by rollmpc fmu; read at fmi2Instantiate)\nguid = {guid}\n");
    for r in real_params() {
        s += &format!("{} = {}\n", r.name, real_text(r.get(p)));
    }
    for r in INT_PARAMS {
        s += &format!("{} = {}\n", r.name, (r.get)(p));
    }
    for r in BOOL_PARAMS {
        s += &format!("{} = {}\n", r.name, (r.get)(p));
    }
    for r in STR_PARAMS {
        s += &format!("{} = {}\n", r.name, (r.get)(p));
    }
    s
}

/// Reads a resource file: (guid, parameters). Every parameter must be there once; the error
/// names the line.
pub fn parse_resource(text: &str) -> Result<(String, Params), String> {
    let mut p = Params::default();
    let mut guid = None;
    let mut seen = std::collections::HashSet::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (k, v) = line
            .split_once('=')
            .map(|(k, v)| (k.trim(), v.trim()))
            .ok_or_else(|| format!("line {}: expected 'name = value', got {line:?}", i + 1))?;
        let bad = |what: &str| format!("line {}: {k} = {v:?}: {what}", i + 1);
        if k == "guid" {
            guid = Some(v.to_string());
            continue;
        }
        if let Some(r) = real_params().iter().find(|r| r.name == k) {
            r.set(&mut p, v.parse::<f64>().map_err(|_| bad("not a real number"))?);
        } else if let Some(r) = INT_PARAMS.iter().find(|r| r.name == k) {
            (r.set)(&mut p, v.parse::<u32>().map_err(|_| bad("not a count"))?);
        } else if let Some(r) = BOOL_PARAMS.iter().find(|r| r.name == k) {
            (r.set)(&mut p, v.parse::<bool>().map_err(|_| bad("not true or false"))?);
        } else if let Some(r) = STR_PARAMS.iter().find(|r| r.name == k) {
            (r.set)(&mut p, v).ok_or_else(|| bad(&format!("must be one of {:?}", r.choices)))?;
        } else {
            return Err(format!("line {}: unknown parameter {k:?}", i + 1));
        }
        if !seen.insert(k.to_string()) {
            return Err(format!("line {}: {k} given twice", i + 1));
        }
    }
    let n = real_params().len() + INT_PARAMS.len() + BOOL_PARAMS.len() + STR_PARAMS.len();
    if seen.len() != n {
        return Err(format!("{} of {n} parameters given", seen.len()));
    }
    Ok((guid.ok_or("no guid line")?, p))
}

/// A GUID from the text it identifies (FNV-1a, two seeds): the same parameters give the same
/// FMU, byte for byte.
pub fn guid_of(text: &str) -> String {
    let fnv = |seed: u64| {
        text.bytes().fold(seed, |h, b| (h ^ b as u64).wrapping_mul(0x100000001b3))
    };
    let (a, b) = (fnv(0xcbf29ce484222325), fnv(0x84222325cbf29ce4));
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// modelDescription.xml for these start values.
pub fn model_description(p: &Params, guid: &str, version: &str) -> String {
    let mut x = String::new();
    x += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    x += &format!(
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"rollmpc\" guid=\"{guid}\" \
         description=\"Roll-over prevention: roll-angle estimator and MPC (Jalali et al. 2018)\" \
         generationTool=\"rollmpc {version}\" variableNamingConvention=\"structured\" numberOfEventIndicators=\"0\">\n"
    );
    x += &format!(
        "  <CoSimulation modelIdentifier=\"{MODEL_IDENTIFIER}\" needsExecutionTool=\"false\" \
         canHandleVariableCommunicationStepSize=\"true\" canInterpolateInputs=\"false\" maxOutputDerivativeOrder=\"0\" \
         canRunAsynchronuously=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\" \
         canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"false\" canSerializeFMUstate=\"false\" \
         providesDirectionalDerivative=\"false\"/>\n"
    );
    x += "  <UnitDefinitions>\n";
    for (name, e) in UNITS {
        let mut attrs = String::new();
        for (k, v) in ["kg", "m", "s", "rad"].iter().zip(e) {
            if *v != 0 {
                attrs += &format!(" {k}=\"{v}\"");
            }
        }
        x += &format!("    <Unit name=\"{}\"><BaseUnit{attrs}/></Unit>\n", xml_escape(name));
    }
    x += "  </UnitDefinitions>\n";
    x += "  <LogCategories>\n    <Category name=\"logStatusError\"/>\n    <Category name=\"logStatusWarning\"/>\n    <Category name=\"logAll\"/>\n  </LogCategories>\n";
    x += &format!("  <DefaultExperiment startTime=\"0\" stopTime=\"10\" stepSize=\"{}\"/>\n", real_text(0.01));
    x += "  <ModelVariables>\n";
    let unit = |u: &str| if u.is_empty() { String::new() } else { format!(" unit=\"{}\"", xml_escape(u)) };
    let mut index = 0usize;
    let mut outputs = Vec::new();
    let mut var = |x: &mut String, name: &str, vr: u32, attrs: &str, desc: &str, body: &str| {
        index += 1;
        *x += &format!(
            "    <ScalarVariable name=\"{}\" valueReference=\"{vr}\" description=\"{}\"{attrs}>\n      {body}\n    </ScalarVariable>\n",
            xml_escape(name),
            xml_escape(desc)
        );
        index
    };
    for (i, (name, u, desc)) in INPUTS.iter().enumerate() {
        var(&mut x, name, VR_INPUT + i as u32, " causality=\"input\" variability=\"continuous\"", desc, &format!("<Real{} start=\"0.0\"/>", unit(u)));
    }
    for (i, (name, u, variability, desc)) in REAL_OUTPUTS.iter().enumerate() {
        let k = var(
            &mut x,
            name,
            VR_REAL_OUTPUT + i as u32,
            &format!(" causality=\"output\" variability=\"{variability}\" initial=\"exact\""),
            desc,
            &format!("<Real{} start=\"0.0\"/>", unit(u)),
        );
        outputs.push(k);
    }
    for (i, (name, desc)) in INT_OUTPUTS.iter().enumerate() {
        let start = if i == OUT_STATUS { crate::capi::ROLLMPC_STATUS_INACTIVE } else { 0 };
        let k = var(&mut x, name, VR_INT_OUTPUT + i as u32, " causality=\"output\" variability=\"discrete\" initial=\"exact\"", desc, &format!("<Integer start=\"{start}\"/>"));
        outputs.push(k);
    }
    let par = " causality=\"parameter\" variability=\"fixed\" initial=\"exact\"";
    for (i, r) in real_params().iter().enumerate() {
        var(&mut x, r.name, VR_REAL_PARAM + i as u32, par, r.description, &format!("<Real{} start=\"{}\"/>", unit(r.unit), real_text(r.get(p))));
    }
    for (i, r) in INT_PARAMS.iter().enumerate() {
        var(&mut x, r.name, VR_INT_PARAM + i as u32, par, r.description, &format!("<Integer start=\"{}\"/>", (r.get)(p)));
    }
    for (i, r) in BOOL_PARAMS.iter().enumerate() {
        var(&mut x, r.name, VR_BOOL_PARAM + i as u32, par, r.description, &format!("<Boolean start=\"{}\"/>", (r.get)(p)));
    }
    for (i, r) in STR_PARAMS.iter().enumerate() {
        let desc = format!("{} (one of: {})", r.description, r.choices.join(", "));
        var(&mut x, r.name, VR_STR_PARAM + i as u32, par, &desc, &format!("<String start=\"{}\"/>", (r.get)(p)));
    }
    x += "  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n";
    for k in outputs {
        x += &format!("      <Unknown index=\"{k}\"/>\n");
    }
    x += "    </Outputs>\n  </ModelStructure>\n</fmiModelDescription>\n";
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_field_has_one_parameter() {
        // the struct patterns below fail to compile when a field is added: then add it here and
        // to the table (the vehicle's fields come from its schema, VehicleParams::FIELDS)
        let MpcTuning { ts: _, n_p: _, n_c: _, ri_max: _, r_t: _, r1_eps: _, r2_eps: _, t_t: _, t_eps: _, min_speed: _, slack_max: _, max_iter: _, friction_limit: _, tyre_model: _, mu: _, steer_preview: _, estimate_friction: _, friction_share_front: _, friction_share_rear: _, ri_output: _, actuators: _, roll_coupling: _, ri_constraint: _, solver: _ } = MpcTuning::paper_simulation();
        let EstimatorTuning { f1: _, f2: _, eta1: _, eta2: _, gamma_u: _, gamma_l: _, xi: _, n_a: _, imu_height: _, imu_x: _, min_speed: _ } = EstimatorTuning::paper_simulation();
        let n = real_params().len() + INT_PARAMS.len() + BOOL_PARAMS.len() + STR_PARAMS.len();
        assert_eq!(n, VehicleParams::FIELDS.len() + 24 + 11);
        let mut names: Vec<&str> = real_params().iter().map(|r| r.name).chain(INT_PARAMS.iter().map(|r| r.name)).chain(BOOL_PARAMS.iter().map(|r| r.name)).chain(STR_PARAMS.iter().map(|r| r.name)).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), n);
    }

    #[test]
    fn resource_round_trip_is_exact() {
        let mut p = Params::default();
        p.vehicle.h_cg = 0.1 + 0.2; // not a short decimal
        p.mpc.actuators = Actuators::Brakes;
        p.mpc.n_p = 17;
        p.mpc.roll_coupling = true;
        let text = resource_text(&p, "{g}");
        let (guid, q) = parse_resource(&text).unwrap();
        assert_eq!(guid, "{g}");
        assert_eq!(p, q);
        assert_ne!(guid_of(&text), guid_of(&resource_text(&Params::default(), "{g}")));
    }

    #[test]
    fn resource_errors_name_the_line() {
        let text = resource_text(&Params::default(), "{g}");
        let bad = text.replace("vehicle.m = 2270.0", "vehicle.m = heavy");
        assert!(parse_resource(&bad).unwrap_err().contains("vehicle.m"));
        let solver_line = format!("mpc.solver = {}", Params::default().mpc.solver.as_str());
        assert!(text.contains(&solver_line));
        let bad = text.replace(&solver_line, "mpc.solver = simplex");
        let e = parse_resource(&bad).unwrap_err();
        assert!(e.contains("mpc.solver") && e.contains("clarabel"), "{e}");
        let short: String = text.lines().filter(|l| !l.starts_with("vehicle.m =")).map(|l| format!("{l}\n")).collect();
        assert!(parse_resource(&short).unwrap_err().contains("of 56"));
    }

    #[test]
    fn value_references_are_unique_and_resolve() {
        let mut all = Vec::new();
        for (base, n) in [(VR_INPUT, INPUTS.len()), (VR_REAL_OUTPUT, REAL_OUTPUTS.len()), (VR_INT_OUTPUT, INT_OUTPUTS.len()), (VR_REAL_PARAM, real_params().len()), (VR_INT_PARAM, INT_PARAMS.len()), (VR_BOOL_PARAM, BOOL_PARAMS.len()), (VR_STR_PARAM, STR_PARAMS.len())] {
            for i in 0..n {
                all.push(base + i as u32);
                assert!(Var::from_vr(base + i as u32).is_some());
            }
        }
        let n = all.len();
        all.sort();
        all.dedup();
        assert_eq!(all.len(), n);
        assert_eq!(Var::from_vr(12), None);
        assert_eq!(Var::from_vr(99999), None);
    }
}
