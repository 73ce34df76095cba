//! # ncap-mujoco — MuJoCo 2.2.2 and the safe layer over it
//!
//! The bottom layer of the host crates: our own bindings to Debian's
//! `libmujoco-dev` (`ffi`, generated once and committed) and the safe
//! layer over them. Nothing outside this crate touches a raw pointer.
//!
//! * [`Model`] owns an `mjModel*` and frees it on drop. MuJoCo never writes
//!   a model after compiling it, and every function we call takes it as
//!   `const mjModel*`, so a model is `Send + Sync`: rollouts share one
//!   through an [`Arc`].
//! * [`Data`] owns an `mjData*` and the `Arc<Model>` it was made for, so the
//!   model outlives it. Stepping mutates it: `Send`, not `Sync` (one per thread).
//! * [`init`] installs the process-wide error and warning handlers *before
//!   any other MuJoCo call* (the default error handler waits for Enter on
//!   stdin and the default warning handler appends to `MUJOCO_LOG.TXT`) and
//!   checks the library version against the header. Every constructor here
//!   calls it, so no code path can reach MuJoCo without it.
//!
//! A fatal MuJoCo error (`mju_error`) becomes [`MjError::Fatal`]. It is
//! caught in C (`src/guard.c`): every MuJoCo call that can raise one goes
//! through a wrapper there that sets a per-thread `setjmp` guard, and our
//! error handler jumps back to it, over C frames only. No Rust frame is
//! unwound through MuJoCo's. The [`Data`] involved is then marked poisoned
//! until it is reset, since MuJoCo was interrupted mid-computation.

#![deny(missing_docs)]

mod ffi;

use std::ffi::{c_char, c_int, CStr, CString};
use std::sync::{Arc, Mutex, Once, OnceLock};

/// The wrappers of `src/guard.c`: each returns 0 when the MuJoCo call
/// completed and 1 when it raised a fatal error (then
/// `ncap_fatal_message`). They take the same pointers as the MuJoCo call
/// they wrap.
mod guard {
    use super::ffi::{mjData, mjModel};
    use std::ffi::{c_char, c_int};

    extern "C" {
        pub fn ncap_install_handlers(warning: extern "C" fn(*const c_char));
        pub fn ncap_fatal_message() -> *const c_char;
        pub fn ncap_step(m: *const mjModel, d: *mut mjData) -> c_int;
        pub fn ncap_step1(m: *const mjModel, d: *mut mjData) -> c_int;
        pub fn ncap_step2(m: *const mjModel, d: *mut mjData) -> c_int;
        pub fn ncap_forward(m: *const mjModel, d: *mut mjData) -> c_int;
        pub fn ncap_reset_data(m: *const mjModel, d: *mut mjData) -> c_int;
        pub fn ncap_make_data(m: *const mjModel, out: *mut *mut mjData) -> c_int;
        pub fn ncap_name2id(
            m: *const mjModel,
            kind: c_int,
            name: *const c_char,
            out: *mut c_int,
        ) -> c_int;
        pub fn ncap_raise(msg: *const c_char) -> c_int;
        pub fn ncap_load_xml(
            xml: *const c_char,
            size: c_int,
            error: *mut c_char,
            error_len: c_int,
            out: *mut *mut mjModel,
        ) -> c_int;
    }
}

/// Errors from the MuJoCo layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MjError {
    /// The shared library's version differs from the headers the bindings
    /// were generated from.
    #[error("MuJoCo library version {library} does not match the header version {header} the bindings were generated from (Debian libmujoco-dev 2.2.2)")]
    Version {
        /// `mj_version()`.
        library: i32,
        /// `mjVERSION_HEADER`.
        header: i32,
    },
    /// `mj_loadXML` rejected the model; the message is MuJoCo's.
    #[error("MuJoCo rejected the model: {0}")]
    Load(String),
    /// MuJoCo raised a fatal error (`mju_error`) inside a call.
    #[error("MuJoCo fatal error: {0}")]
    Fatal(String),
    /// The data was interrupted by a fatal error and must be reset first.
    #[error("MuJoCo data is poisoned by an earlier fatal error; reset it first")]
    Poisoned,
    /// A name that the model does not contain.
    #[error("model has no {kind} named {name:?}")]
    UnknownName {
        /// Object kind.
        kind: &'static str,
        /// The name looked up.
        name: String,
    },
    /// A model too large for the in-memory file system, or with a NUL byte.
    #[error("cannot place model XML in MuJoCo's virtual file system: {0}")]
    Vfs(&'static str),
}

/// The last warning text MuJoCo reported (it reports each kind once per data).
static LAST_WARNING: Mutex<Option<String>> = Mutex::new(None);

extern "C" fn on_warning(msg: *const c_char) {
    if msg.is_null() {
        return;
    }
    // SAFETY: MuJoCo passes a NUL-terminated message buffer that lives for
    // the duration of this call; we copy it out immediately.
    let text = unsafe { CStr::from_ptr(msg) }
        .to_string_lossy()
        .into_owned();
    if let Ok(mut last) = LAST_WARNING.lock() {
        *last = Some(text);
    }
}

/// The most recent MuJoCo warning message, if any.
pub fn last_warning() -> Option<String> {
    LAST_WARNING.lock().ok().and_then(|w| w.clone())
}

/// Install the handlers (once per process) and check the library version.
/// Called by every constructor in this module; safe to call any number of times.
pub fn init() -> Result<(), MjError> {
    static HANDLERS: Once = Once::new();
    static VERSION: OnceLock<Result<(), MjError>> = OnceLock::new();
    HANDLERS.call_once(|| {
        // SAFETY: sets MuJoCo's process-wide handler globals; `Once`
        // makes this the only write, and it happens before any other
        // MuJoCo call of ours. `on_warning` never unwinds.
        unsafe { guard::ncap_install_handlers(on_warning) }
    });
    VERSION
        .get_or_init(|| {
            // SAFETY: mj_version has no preconditions.
            let library = unsafe { ffi::mj_version() };
            let header = ffi::mjVERSION_HEADER as i32;
            if library == header {
                Ok(())
            } else {
                Err(MjError::Version { library, header })
            }
        })
        .clone()
}

/// Raise a MuJoCo fatal error (`mju_error`) with `message` and return what
/// came back: proof that the handler path turns MuJoCo's fatal errors into
/// Rust errors without blocking or exiting. Real fatal errors (e.g. MuJoCo
/// running out of its stack mid-step) take exactly this path.
pub fn raise_fatal(message: &str) -> Result<(), MjError> {
    init()?;
    let msg =
        CString::new(message.replace('\0', " ")).map_err(|_| MjError::Vfs("NUL in message"))?;
    // SAFETY: a valid NUL-terminated string; the wrapper's guard catches
    // the error it raises.
    fatal(unsafe { guard::ncap_raise(msg.as_ptr()) })
}

/// A wrapper's return code as a result: 1 is a fatal error, whose message
/// the guard kept for this thread.
fn fatal(code: c_int) -> Result<(), MjError> {
    if code == 0 {
        return Ok(());
    }
    // SAFETY: a NUL-terminated per-thread buffer that only the next fatal
    // error on this thread overwrites; copied out at once.
    let text = unsafe { CStr::from_ptr(guard::ncap_fatal_message()) }
        .to_string_lossy()
        .into_owned();
    Err(MjError::Fatal(text))
}

/// The object kinds we look up by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjKind {
    /// A body.
    Body,
    /// A joint.
    Joint,
    /// An actuator.
    Actuator,
    /// A sensor.
    Sensor,
    /// A site.
    Site,
    /// A geom.
    Geom,
}

impl ObjKind {
    fn code(self) -> c_int {
        (match self {
            ObjKind::Body => ffi::mjtObj__mjOBJ_BODY,
            ObjKind::Joint => ffi::mjtObj__mjOBJ_JOINT,
            ObjKind::Actuator => ffi::mjtObj__mjOBJ_ACTUATOR,
            ObjKind::Sensor => ffi::mjtObj__mjOBJ_SENSOR,
            ObjKind::Site => ffi::mjtObj__mjOBJ_SITE,
            ObjKind::Geom => ffi::mjtObj__mjOBJ_GEOM,
        }) as c_int
    }
    fn name(self) -> &'static str {
        match self {
            ObjKind::Body => "body",
            ObjKind::Joint => "joint",
            ObjKind::Actuator => "actuator",
            ObjKind::Sensor => "sensor",
            ObjKind::Site => "site",
            ObjKind::Geom => "geom",
        }
    }
}

/// The simulation warnings we watch to detect instability.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Warning {
    /// NaN/Inf or huge value in qpos: MuJoCo resets the data.
    BadQpos,
    /// NaN/Inf or huge value in qvel: MuJoCo resets the data.
    BadQvel,
    /// NaN/Inf or huge value in qacc: MuJoCo resets the data.
    BadQacc,
    /// NaN/Inf in ctrl: MuJoCo zeroes actuator forces for the step.
    BadCtrl,
}

impl Warning {
    /// All watched warnings.
    pub const ALL: [Warning; 4] = [
        Warning::BadQpos,
        Warning::BadQvel,
        Warning::BadQacc,
        Warning::BadCtrl,
    ];
    fn index(self) -> usize {
        (match self {
            Warning::BadQpos => ffi::mjtWarning__mjWARN_BADQPOS,
            Warning::BadQvel => ffi::mjtWarning__mjWARN_BADQVEL,
            Warning::BadQacc => ffi::mjtWarning__mjWARN_BADQACC,
            Warning::BadCtrl => ffi::mjtWarning__mjWARN_BADCTRL,
        }) as usize
    }
}

/// A compiled model. Owns its `mjModel*`.
pub struct Model {
    ptr: *mut ffi::mjModel,
}

// SAFETY: MuJoCo does not mutate an mjModel after mj_loadXML returns, and we
// expose no method that writes it; all MuJoCo calls we make take it `const`.
// Sharing it read-only across threads is what MuJoCo documents for parallel
// rollouts (one mjData per thread).
unsafe impl Send for Model {}
// SAFETY: see above: every access through &Model is a read.
unsafe impl Sync for Model {}

impl std::fmt::Debug for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Model")
            .field("nq", &self.nq())
            .field("nu", &self.nu())
            .field("nsensordata", &self.nsensordata())
            .finish()
    }
}

impl Model {
    /// Compile a model from MJCF text (via MuJoCo's virtual file system,
    /// since 2.2.2 has no load-from-string call).
    pub fn from_xml(xml: &str) -> Result<Arc<Model>, MjError> {
        init()?;
        let size = c_int::try_from(xml.len()).map_err(|_| MjError::Vfs("model too large"))?;
        let mut error = vec![0 as c_char; 1024];
        let mut ptr = std::ptr::null_mut();
        // SAFETY: `xml` holds `size` readable bytes (copied, not read as a C
        // string), `error` has the length we pass, and `ptr` is a valid out
        // pointer. The wrapper frees its file system on every path.
        let code = unsafe {
            guard::ncap_load_xml(
                xml.as_ptr() as *const c_char,
                size,
                error.as_mut_ptr(),
                error.len() as c_int,
                &mut ptr,
            )
        };
        match code {
            0 | 1 => fatal(code)?,
            2 => return Err(MjError::Vfs("out of memory for the file system")),
            3 => return Err(MjError::Vfs("VFS full")),
            4 => return Err(MjError::Vfs("duplicate file name")),
            _ => {
                return Err(MjError::Vfs(
                    "the model's file vanished from the file system",
                ))
            }
        }
        if ptr.is_null() {
            // SAFETY: MuJoCo NUL-terminates the message within the buffer.
            let msg = unsafe { CStr::from_ptr(error.as_ptr()) }
                .to_string_lossy()
                .trim()
                .to_owned();
            return Err(MjError::Load(msg));
        }
        Ok(Arc::new(Model { ptr }))
    }

    fn raw(&self) -> &ffi::mjModel {
        // SAFETY: ptr is non-null and valid for the lifetime of self.
        unsafe { &*self.ptr }
    }

    /// Number of generalised coordinates.
    pub fn nq(&self) -> usize {
        self.raw().nq as usize
    }
    /// Number of degrees of freedom.
    pub fn nv(&self) -> usize {
        self.raw().nv as usize
    }
    /// Number of actuators.
    pub fn nu(&self) -> usize {
        self.raw().nu as usize
    }
    /// Number of joints.
    pub fn njnt(&self) -> usize {
        self.raw().njnt as usize
    }
    /// Number of bodies, the world included.
    pub fn nbody(&self) -> usize {
        self.raw().nbody as usize
    }
    /// Length of `sensordata`.
    pub fn nsensordata(&self) -> usize {
        self.raw().nsensordata as usize
    }
    /// Physics timestep in seconds.
    pub fn timestep(&self) -> f64 {
        self.raw().opt.timestep
    }
    /// Fluid density.
    pub fn density(&self) -> f64 {
        self.raw().opt.density
    }

    /// Joint `j`'s range, or `None` if it is unlimited (or out of range).
    pub fn joint_range(&self, j: usize) -> Option<(f64, f64)> {
        if j >= self.njnt() {
            return None;
        }
        let m = self.raw();
        // SAFETY: j < njnt; jnt_limited has njnt entries, jnt_range 2*njnt.
        unsafe {
            if *m.jnt_limited.add(j) == 0 {
                return None;
            }
            Some((*m.jnt_range.add(2 * j), *m.jnt_range.add(2 * j + 1)))
        }
    }

    /// Whether joint `j` is a hinge.
    pub fn joint_is_hinge(&self, j: usize) -> bool {
        j < self.njnt()
            // SAFETY: j < njnt; jnt_type has njnt entries.
            && unsafe { *self.raw().jnt_type.add(j) } == ffi::mjtJoint__mjJNT_HINGE as c_int
    }

    /// Address of joint `j` in qpos.
    pub fn joint_qpos_adr(&self, j: usize) -> Option<usize> {
        // SAFETY: j < njnt; jnt_qposadr has njnt entries.
        (j < self.njnt()).then(|| unsafe { *self.raw().jnt_qposadr.add(j) } as usize)
    }

    /// Address of sensor `s` in sensordata.
    pub fn sensor_adr(&self, s: usize) -> Option<usize> {
        // SAFETY: s < nsensor; sensor_adr has nsensor entries.
        (s < self.raw().nsensor as usize).then(|| unsafe { *self.raw().sensor_adr.add(s) } as usize)
    }

    /// Number of geoms.
    pub fn ngeom(&self) -> usize {
        self.raw().ngeom as usize
    }

    /// Geom `g`'s first size parameter (a sphere's radius).
    pub fn geom_radius(&self, g: usize) -> Option<f64> {
        // SAFETY: g < ngeom; geom_size has 3*ngeom entries.
        (g < self.ngeom()).then(|| unsafe { *self.raw().geom_size.add(3 * g) })
    }

    /// The mocap index of body `b`, if it is a mocap body.
    pub fn body_mocap(&self, b: usize) -> Option<usize> {
        if b >= self.nbody() {
            return None;
        }
        // SAFETY: b < nbody; body_mocapid has nbody entries (-1: not mocap).
        usize::try_from(unsafe { *self.raw().body_mocapid.add(b) }).ok()
    }

    /// Number of mocap bodies.
    pub fn nmocap(&self) -> usize {
        self.raw().nmocap as usize
    }

    /// The id of a named object.
    pub fn id(&self, kind: ObjKind, name: &str) -> Result<usize, MjError> {
        let unknown = || MjError::UnknownName {
            kind: kind.name(),
            name: name.to_owned(),
        };
        let cname = CString::new(name).map_err(|_| unknown())?;
        let mut id = -1;
        // SAFETY: valid model, valid object code, NUL-terminated name, and
        // `id` a valid out pointer.
        fatal(unsafe { guard::ncap_name2id(self.ptr, kind.code(), cname.as_ptr(), &mut id) })?;
        usize::try_from(id).map_err(|_| unknown())
    }
}

impl Drop for Model {
    fn drop(&mut self) {
        // SAFETY: we own ptr, created by mj_loadXML; every Data holds an Arc
        // to us, so none outlives this.
        unsafe { ffi::mj_deleteModel(self.ptr) }
    }
}

/// Simulation state for one model. Owns its `mjData*`.
pub struct Data {
    ptr: *mut ffi::mjData,
    model: Arc<Model>,
    poisoned: bool,
}

// SAFETY: an mjData is plain memory owned by this value; MuJoCo keeps no
// thread-local or global reference to it, so moving it to another thread is
// fine. It is not Sync: stepping mutates it.
unsafe impl Send for Data {}

impl std::fmt::Debug for Data {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Data")
            .field("time", &self.time())
            .field("poisoned", &self.poisoned)
            .finish()
    }
}

impl Data {
    /// Fresh data for `model`, at the model's default state.
    pub fn new(model: &Arc<Model>) -> Result<Data, MjError> {
        init()?;
        let mut ptr = std::ptr::null_mut();
        // SAFETY: model.ptr is a valid compiled model and `ptr` a valid out
        // pointer.
        fatal(unsafe { guard::ncap_make_data(model.ptr, &mut ptr) })?;
        if ptr.is_null() {
            return Err(MjError::Fatal("mj_makeData returned NULL".into()));
        }
        Ok(Data {
            ptr,
            model: Arc::clone(model),
            poisoned: false,
        })
    }

    /// The model this data belongs to.
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    fn raw(&self) -> &ffi::mjData {
        // SAFETY: ptr is non-null and valid for the lifetime of self.
        unsafe { &*self.ptr }
    }

    fn check(&self) -> Result<(), MjError> {
        if self.poisoned {
            Err(MjError::Poisoned)
        } else {
            Ok(())
        }
    }

    fn run(
        &mut self,
        f: unsafe extern "C" fn(*const ffi::mjModel, *mut ffi::mjData) -> c_int,
    ) -> Result<(), MjError> {
        self.check()?;
        let (m, d) = (self.model.ptr as *const ffi::mjModel, self.ptr);
        // SAFETY: m and d are valid and d was made for m (we hold m's Arc).
        let r = fatal(unsafe { f(m, d) });
        if r.is_err() {
            self.poisoned = true;
        }
        r
    }

    /// Back to the model's default state (`mj_resetData`); clears poisoning
    /// and warning counters.
    pub fn reset(&mut self) -> Result<(), MjError> {
        let (m, d) = (self.model.ptr as *const ffi::mjModel, self.ptr);
        // SAFETY: valid pair, see `run`.
        fatal(unsafe { guard::ncap_reset_data(m, d) })?;
        self.poisoned = false;
        Ok(())
    }

    /// `mj_step`: one full physics step.
    pub fn step(&mut self) -> Result<(), MjError> {
        self.run(guard::ncap_step)
    }
    /// `mj_step1`: position and velocity stages (sensors included), no integration.
    pub fn step1(&mut self) -> Result<(), MjError> {
        self.run(guard::ncap_step1)
    }
    /// `mj_step2`: actuation, acceleration and integration, after `step1`.
    pub fn step2(&mut self) -> Result<(), MjError> {
        self.run(guard::ncap_step2)
    }
    /// `mj_forward`: all stages, no integration.
    pub fn forward(&mut self) -> Result<(), MjError> {
        self.run(guard::ncap_forward)
    }

    /// Simulation time in seconds.
    pub fn time(&self) -> f64 {
        self.raw().time
    }

    /// How often warning `w` has occurred since the last reset.
    pub fn warning_count(&self, w: Warning) -> i32 {
        self.raw().warning[w.index()].number
    }

    /// Generalised positions (`nq`).
    pub fn qpos(&self) -> &[f64] {
        // SAFETY: qpos has nq entries for the data's lifetime; &self borrow
        // prevents concurrent mutation through this wrapper.
        unsafe { std::slice::from_raw_parts(self.raw().qpos, self.model.nq()) }
    }
    /// Generalised positions, writable.
    pub fn qpos_mut(&mut self) -> &mut [f64] {
        let n = self.model.nq();
        // SAFETY: as for qpos; &mut self gives exclusive access.
        unsafe { std::slice::from_raw_parts_mut(self.raw().qpos, n) }
    }
    /// Generalised velocities (`nv`).
    pub fn qvel(&self) -> &[f64] {
        // SAFETY: qvel has nv entries.
        unsafe { std::slice::from_raw_parts(self.raw().qvel, self.model.nv()) }
    }
    /// Generalised velocities, writable.
    pub fn qvel_mut(&mut self) -> &mut [f64] {
        let n = self.model.nv();
        // SAFETY: qvel has nv entries; exclusive through &mut self.
        unsafe { std::slice::from_raw_parts_mut(self.raw().qvel, n) }
    }
    /// Controls (`nu`), writable.
    pub fn ctrl_mut(&mut self) -> &mut [f64] {
        let n = self.model.nu();
        // SAFETY: ctrl has nu entries; exclusive through &mut self.
        unsafe { std::slice::from_raw_parts_mut(self.raw().ctrl, n) }
    }
    /// Controls (`nu`).
    pub fn ctrl(&self) -> &[f64] {
        // SAFETY: ctrl has nu entries.
        unsafe { std::slice::from_raw_parts(self.raw().ctrl, self.model.nu()) }
    }
    /// Sensor readings (`nsensordata`), as of the last position/velocity stage.
    pub fn sensordata(&self) -> &[f64] {
        // SAFETY: sensordata has nsensordata entries.
        unsafe { std::slice::from_raw_parts(self.raw().sensordata, self.model.nsensordata()) }
    }
    /// World position of body `b`.
    pub fn body_xpos(&self, b: usize) -> Option<[f64; 3]> {
        if b >= self.model.nbody() {
            return None;
        }
        // SAFETY: xpos has 3*nbody entries and b < nbody.
        let p = unsafe { std::slice::from_raw_parts(self.raw().xpos.add(3 * b), 3) };
        Some([p[0], p[1], p[2]])
    }
    /// World position of geom `g` (as of the last position stage).
    pub fn geom_xpos(&self, g: usize) -> Option<[f64; 3]> {
        if g >= self.model.ngeom() {
            return None;
        }
        // SAFETY: geom_xpos has 3*ngeom entries and g < ngeom.
        let p = unsafe { std::slice::from_raw_parts(self.raw().geom_xpos.add(3 * g), 3) };
        Some([p[0], p[1], p[2]])
    }

    /// Place mocap body `m` at `pos` (takes effect at the next position
    /// stage). Returns `false` if there is no such mocap body.
    pub fn set_mocap_pos(&mut self, m: usize, pos: [f64; 3]) -> bool {
        if m >= self.model.nmocap() {
            return false;
        }
        // SAFETY: mocap_pos has 3*nmocap entries and m < nmocap; &mut self
        // gives exclusive access.
        let p = unsafe { std::slice::from_raw_parts_mut(self.raw().mocap_pos.add(3 * m), 3) };
        p.copy_from_slice(&pos);
        true
    }

    /// World orientation of body `b` as a row-major 3×3 matrix.
    pub fn body_xmat(&self, b: usize) -> Option<[f64; 9]> {
        if b >= self.model.nbody() {
            return None;
        }
        // SAFETY: xmat has 9*nbody entries and b < nbody.
        let p = unsafe { std::slice::from_raw_parts(self.raw().xmat.add(9 * b), 9) };
        let mut out = [0.0; 9];
        out.copy_from_slice(p);
        Some(out)
    }
}

impl Drop for Data {
    fn drop(&mut self) {
        // SAFETY: we own ptr, created by mj_makeData; the model outlives it
        // through our Arc.
        unsafe { ffi::mj_deleteData(self.ptr) }
    }
}
