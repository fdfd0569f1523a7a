//! The one table of the FMU's variables (docs/integration.md): inputs, outputs and every field
//! of `VehicleParams`, `MpcTuning` and `EstimatorTuning` as a parameter named `vehicle.<field>`,
//! `mpc.<field>`, `estimator.<field>` — the tables and keys of a vehicle file (`rollmpc.files`),
//! so one name means one thing in the TOML file, the FMU and the Python dataclasses (a plain
//! `min_speed` would be ambiguous: the MPC and the estimator each have one). The binary reads its
//! start values from `resources/rollmpc_parameters.txt`; `modelDescription.xml` and that file are
//! both written from this table (`model_description`, `resource_text`), so they cannot disagree.

use rollcore::{EstimatorTuning, Field, Kind, MpcTuning, Value, VehicleParams};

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

/// Which parameter set a parameter belongs to, and its field there (`T::FIELDS`, the schema
/// every interface reads).
#[derive(Clone, Copy)]
enum Of {
    Vehicle(&'static Field<VehicleParams>),
    Mpc(&'static Field<MpcTuning>),
    Estimator(&'static Field<EstimatorTuning>),
}

/// A parameter of the FMU: `vehicle.<field>`, `mpc.<field>` or `estimator.<field>`, of the
/// field's kind (Real, Integer, Boolean, String naming one of its choices).
pub struct Param {
    pub name: &'static str,
    pub unit: &'static str,
    pub description: &'static str,
    pub kind: Kind,
    of: Of,
}

impl Param {
    pub fn get(&self, p: &Params) -> Value<'static> {
        match self.of {
            Of::Vehicle(f) => f.get(&p.vehicle),
            Of::Mpc(f) => f.get(&p.mpc),
            Of::Estimator(f) => f.get(&p.estimator),
        }
    }

    /// Sets the parameter; a value of another kind, a negative count or an unknown choice is an
    /// error naming it and, for a choice, the choices (ranges are checked with the whole set).
    pub fn set(&self, p: &mut Params, v: Value<'_>) -> Result<(), String> {
        let r = match self.of {
            Of::Vehicle(f) => f.set(&mut p.vehicle, v),
            Of::Mpc(f) => f.set(&mut p.mpc, v),
            Of::Estimator(f) => f.set(&mut p.estimator, v),
        };
        r.map_err(|e| match (self.kind, v) {
            (Kind::Choice(names), Value::Choice(c)) => format!("parameter {} = {c:?}: must be one of {}", self.name, names.join(", ")),
            _ => format!("parameter {}: {e}", self.name),
        })
    }

    pub fn real(&self, p: &Params) -> f64 {
        match self.get(p) {
            Value::Real(x) => x,
            _ => f64::NAN,
        }
    }

    pub fn int(&self, p: &Params) -> i64 {
        match self.get(p) {
            Value::Int(i) => i,
            _ => 0,
        }
    }

    pub fn boolean(&self, p: &Params) -> bool {
        matches!(self.get(p), Value::Bool(true))
    }

    pub fn choice(&self, p: &Params) -> &'static str {
        match self.get(p) {
            Value::Choice(c) => c,
            _ => "",
        }
    }
}

/// Every parameter, in the schemas' order (the vehicle's, the MPC's, the estimator's).
fn params() -> &'static [Param] {
    static ALL: std::sync::OnceLock<Vec<Param>> = std::sync::OnceLock::new();
    ALL.get_or_init(|| {
        fn param<T>(set: &str, f: &'static Field<T>, of: Of) -> Param {
            Param { name: Box::leak(format!("{set}.{}", f.name).into_boxed_str()), unit: f.unit, description: f.description, kind: f.kind, of }
        }
        let v = VehicleParams::FIELDS.iter().map(|f| param("vehicle", f, Of::Vehicle(f)));
        let m = MpcTuning::FIELDS.iter().map(|f| param("mpc", f, Of::Mpc(f)));
        let e = EstimatorTuning::FIELDS.iter().map(|f| param("estimator", f, Of::Estimator(f)));
        v.chain(m).chain(e).collect()
    })
}

/// The parameters of one FMI type, in `params()`' order (their value references count from
/// `VR_*_PARAM` in this order).
fn of_kind(which: fn(Kind) -> bool) -> Vec<&'static Param> {
    params().iter().filter(|p| which(p.kind)).collect()
}

macro_rules! kind_list {
    ($name:ident, $pat:pat) => {
        pub fn $name() -> &'static [&'static Param] {
            static L: std::sync::OnceLock<Vec<&'static Param>> = std::sync::OnceLock::new();
            L.get_or_init(|| of_kind(|k| matches!(k, $pat)))
        }
    };
}
kind_list!(real_params, Kind::Real);
kind_list!(int_params, Kind::Int);
kind_list!(bool_params, Kind::Bool);
kind_list!(str_params, Kind::Choice(_));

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
            .or_else(|| within(VR_INT_PARAM, int_params().len()).map(Var::IntParam))
            .or_else(|| within(VR_BOOL_PARAM, bool_params().len()).map(Var::BoolParam))
            .or_else(|| within(VR_STR_PARAM, str_params().len()).map(Var::StrParam))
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
        s += &format!("{} = {}\n", r.name, real_text(r.real(p)));
    }
    for r in int_params() {
        s += &format!("{} = {}\n", r.name, r.int(p));
    }
    for r in bool_params() {
        s += &format!("{} = {}\n", r.name, r.boolean(p));
    }
    for r in str_params() {
        s += &format!("{} = {}\n", r.name, r.choice(p));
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
        let r = params().iter().find(|r| r.name == k).ok_or_else(|| format!("line {}: unknown parameter {k:?}", i + 1))?;
        let value = match r.kind {
            Kind::Real => Value::Real(v.parse::<f64>().map_err(|_| bad("not a real number"))?),
            Kind::Int => Value::Int(v.parse::<u32>().map_err(|_| bad("not a count"))? as i64),
            Kind::Bool => Value::Bool(v.parse::<bool>().map_err(|_| bad("not true or false"))?),
            Kind::Choice(_) => Value::Choice(v),
        };
        r.set(&mut p, value).map_err(|e| format!("line {}: {e}", i + 1))?;
        if !seen.insert(k.to_string()) {
            return Err(format!("line {}: {k} given twice", i + 1));
        }
    }
    let n = params().len();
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
        var(&mut x, r.name, VR_REAL_PARAM + i as u32, par, r.description, &format!("<Real{} start=\"{}\"/>", unit(r.unit), real_text(r.real(p))));
    }
    for (i, r) in int_params().iter().enumerate() {
        var(&mut x, r.name, VR_INT_PARAM + i as u32, par, r.description, &format!("<Integer start=\"{}\"/>", r.int(p)));
    }
    for (i, r) in bool_params().iter().enumerate() {
        var(&mut x, r.name, VR_BOOL_PARAM + i as u32, par, r.description, &format!("<Boolean start=\"{}\"/>", r.boolean(p)));
    }
    for (i, r) in str_params().iter().enumerate() {
        let choices = match r.kind {
            Kind::Choice(names) => names.join(", "),
            _ => String::new(),
        };
        let desc = format!("{} (one of: {choices})", r.description);
        var(&mut x, r.name, VR_STR_PARAM + i as u32, par, &desc, &format!("<String start=\"{}\"/>", r.choice(p)));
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
    use rollcore::Actuators;

    #[test]
    fn every_field_has_one_parameter() {
        let n = real_params().len() + int_params().len() + bool_params().len() + str_params().len();
        assert_eq!(n, VehicleParams::FIELDS.len() + MpcTuning::FIELDS.len() + EstimatorTuning::FIELDS.len());
        let mut names: Vec<&str> = params().iter().map(|r| r.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), n);
        assert_eq!(str_params().len(), 5);
        assert_eq!(int_params().len(), 4);
        assert_eq!(bool_params().len(), 3);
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
        let e = parse_resource(&short).unwrap_err();
        assert!(e.contains(&format!("{} of {} parameters", params().len() - 1, params().len())), "{e}");
    }

    #[test]
    fn value_references_are_unique_and_resolve() {
        let mut all = Vec::new();
        for (base, n) in [(VR_INPUT, INPUTS.len()), (VR_REAL_OUTPUT, REAL_OUTPUTS.len()), (VR_INT_OUTPUT, INT_OUTPUTS.len()), (VR_REAL_PARAM, real_params().len()), (VR_INT_PARAM, int_params().len()), (VR_BOOL_PARAM, bool_params().len()), (VR_STR_PARAM, str_params().len())] {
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
