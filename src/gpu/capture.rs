//! Frame captures for RenderDoc (`--capture FRAMES[:FILE]`) through its in-application API.
//! tetradisp renders offscreen and never presents, so RenderDoc sees no frame boundary of its
//! own. The API's StartFrameCapture/EndFrameCapture bracket exactly the chosen frames of the
//! command's frame loop: counted over every frame the command submits, warm-up included,
//! from 0. The API only exists when RenderDoc has injected its library into this process;
//! it is found with dlopen(RTLD_NOLOAD) and never loaded by tetradisp itself, so a run
//! without --capture is the same program it always was.

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use ash::vk::Handle;

use crate::{Error, Result};

/// eRENDERDOC_API_Version_1_6_0: the version RenderDoc 1.24 (Debian 12) offers.
const API_1_6_0: c_int = 10600;

type GetApi = unsafe extern "C" fn(version: c_int, out: *mut *mut c_void) -> c_int;
type DevWnd = unsafe extern "C" fn(device: *mut c_void, window: *mut c_void);
type DevWndRet = unsafe extern "C" fn(device: *mut c_void, window: *mut c_void) -> u32;

/// RENDERDOC_API_1_6_0 (renderdoc_app.h): a struct of function pointers, in this order.
/// Entries tetradisp does not call are kept as opaque pointers for their place.
#[repr(C)]
struct Api {
    get_api_version: unsafe extern "C" fn(*mut c_int, *mut c_int, *mut c_int),
    _set_capture_option_u32: *const c_void,
    _set_capture_option_f32: *const c_void,
    _get_capture_option_u32: *const c_void,
    _get_capture_option_f32: *const c_void,
    _set_focus_toggle_keys: *const c_void,
    _set_capture_keys: *const c_void,
    _get_overlay_bits: *const c_void,
    _mask_overlay_bits: *const c_void,
    _remove_hooks: *const c_void,
    _unload_crash_handler: *const c_void,
    set_capture_file_path_template: unsafe extern "C" fn(*const c_char),
    _get_capture_file_path_template: *const c_void,
    get_num_captures: unsafe extern "C" fn() -> u32,
    get_capture: unsafe extern "C" fn(u32, *mut c_char, *mut u32, *mut u64) -> u32,
    trigger_capture: unsafe extern "C" fn(),
    _is_target_control_connected: *const c_void,
    _launch_replay_ui: *const c_void,
    _set_active_window: *const c_void,
    start_frame_capture: DevWnd,
    _is_frame_capturing: *const c_void,
    end_frame_capture: DevWndRet,
    _trigger_multi_frame_capture: *const c_void,
    set_capture_file_comments: unsafe extern "C" fn(*const c_char, *const c_char),
    _discard_frame_capture: *const c_void,
    _show_replay_ui: *const c_void,
    set_capture_title: unsafe extern "C" fn(*const c_char),
}

/// What `--capture` asked for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CaptureRequest {
    /// Frame indices of the command's frame loop, from 0, end exclusive.
    pub frames: Range<u64>,
    pub file: Option<PathBuf>,
}

impl std::str::FromStr for CaptureRequest {
    type Err = String;
    /// `N`, `A-B` (inclusive) or either with `:FILE.rdc`.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let (frames, file) = match s.split_once(':') {
            Some((f, p)) if !p.is_empty() => (f, Some(PathBuf::from(p))),
            Some(_) => return Err(format!("--capture {s:?}: an empty file name after ':'")),
            None => (s, None),
        };
        let index = |t: &str| {
            t.trim().parse::<u64>().map_err(|_| {
                format!("--capture {s:?}: FRAMES is a frame index N or a range A-B (from 0)")
            })
        };
        let frames = match frames.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (index(a)?, index(b)?);
                if b < a {
                    return Err(format!("--capture {s:?}: the range ends before it starts"));
                }
                a..b + 1
            }
            None => {
                let n = index(frames)?;
                n..n + 1
            }
        };
        if let Some(f) = &file {
            if f.extension().and_then(|e| e.to_str()) != Some("rdc") {
                return Err(format!(
                    "--capture {s:?}: the capture file must end in .rdc"
                ));
            }
        }
        Ok(Self { frames, file })
    }
}

/// The capture of this process: armed by the command line, attached to the instance when
/// the device is made, stepped by the frame loop.
static CAPTURE: Mutex<Option<FrameCapture>> = Mutex::new(None);

fn with<T>(f: impl FnOnce(&mut FrameCapture) -> T) -> Option<T> {
    CAPTURE
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .as_mut()
        .map(f)
}

/// Arms the capture for this command's frames: RenderDoc's API is looked up (exit 2 if it is
/// not loaded) and attached to `instance`.
pub fn arm(
    request: CaptureRequest,
    instance: ash::vk::Instance,
    default_file: &Path,
    comments: String,
) -> Result<()> {
    let c = FrameCapture::new(request, instance, default_file, comments)?;
    *CAPTURE.lock().unwrap_or_else(|e| e.into_inner()) = Some(c);
    Ok(())
}

/// Adds a line to the capture's comments (the scene, the method, the switches).
pub fn comment(line: &str) {
    with(|c| {
        c.comments.push('\n');
        c.comments.push_str(line);
    });
}

/// Before a frame loop records a frame (starts the capture at its first frame).
pub fn before_frame() {
    with(|c| c.before_frame());
}

/// After a frame loop submitted a frame (ends the capture after its last frame).
pub fn after_frame() -> Result<()> {
    with(|c| c.after_frame()).unwrap_or(Ok(()))
}

/// Once the command is done: the capture RenderDoc wrote (under its temporary name) and
/// where it goes; None without --capture.
pub fn finish() -> Option<Result<(PathBuf, PathBuf)>> {
    let c = CAPTURE.lock().unwrap_or_else(|e| e.into_inner()).take()?;
    Some(c.finish())
}

struct FrameCapture {
    api: &'static Api,
    instance: *mut c_void,
    request: CaptureRequest,
    /// The final path, and where RenderDoc is told to write (same folder, renamed on commit).
    file: PathBuf,
    comments: String,
    next_frame: u64,
    written: Option<PathBuf>,
}

// SAFETY: the API table is process-global and RenderDoc's entry points are thread-safe for
// the calls made here; the instance pointer is only passed back to RenderDoc.
unsafe impl Send for FrameCapture {}

/// How to start tetradisp under RenderDoc, for the error where it is not.
pub const HOW_TO_START: &str =
    "run it under RenderDoc: `renderdoccmd capture -w -d . tetradisp …` \
    (Debian: renderdoccmd), or with `ENABLE_VULKAN_RENDERDOC_CAPTURE=1 \
    LD_PRELOAD=/usr/lib/librenderdoc.so tetradisp …`";

impl FrameCapture {
    /// The API of the RenderDoc already injected into this process, or exit 2 saying how
    /// to start it. `comments` goes into the capture (scene, method, switches).
    fn new(
        request: CaptureRequest,
        instance: ash::vk::Instance,
        default_file: &Path,
        comments: String,
    ) -> Result<Self> {
        let api = load_api()?;
        let file = request.file.clone().unwrap_or_else(|| default_file.into());
        let name = file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        // RenderDoc appends `_frameN.rdc` to the template.
        let template = file.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
        let c = path_cstring(&template)?;
        // SAFETY: a valid NUL-terminated path; RenderDoc copies it.
        unsafe { (api.set_capture_file_path_template)(c.as_ptr()) };
        Ok(Self {
            api,
            // RENDERDOC_DEVICEPOINTER_FROM_VKINSTANCE: the dispatch table pointer the
            // instance handle points at.
            // SAFETY: a live VkInstance is a pointer to its loader dispatch table.
            instance: unsafe { *(instance.as_raw() as *const *mut c_void) },
            request,
            file,
            comments,
            next_frame: 0,
            written: None,
        })
    }

    /// Called by the frame loop before it records a frame.
    fn before_frame(&mut self) {
        if self.next_frame == self.request.frames.start {
            // SAFETY: the instance's device pointer, no window (offscreen).
            unsafe { (self.api.start_frame_capture)(self.instance, std::ptr::null_mut()) };
        }
    }

    /// Called by the frame loop after it submitted a frame.
    fn after_frame(&mut self) -> Result<()> {
        let this = self.next_frame;
        self.next_frame += 1;
        if this + 1 != self.request.frames.end {
            return Ok(());
        }
        // SAFETY: ends the capture begun in before_frame on the same device pointer.
        let ok = unsafe { (self.api.end_frame_capture)(self.instance, std::ptr::null_mut()) };
        if ok == 0 {
            return Err(Error::Runtime(
                "RenderDoc: EndFrameCapture failed (no capture was in progress)".into(),
            ));
        }
        // SAFETY: plain queries of the API; the buffer is sized by the first call.
        let path = unsafe {
            let n = (self.api.get_num_captures)();
            let mut len = 0u32;
            let mut ts = 0u64;
            if n == 0 || (self.api.get_capture)(n - 1, std::ptr::null_mut(), &mut len, &mut ts) == 0
            {
                return Err(Error::Runtime("RenderDoc wrote no capture".into()));
            }
            let mut buf = vec![0u8; len as usize + 1];
            (self.api.get_capture)(n - 1, buf.as_mut_ptr().cast(), &mut len, &mut ts);
            PathBuf::from(
                CStr::from_bytes_until_nul(&buf)
                    .map_err(|_| Error::Runtime("RenderDoc: a capture path without NUL".into()))?
                    .to_string_lossy()
                    .into_owned(),
            )
        };
        let c_path = path_cstring(&path)?;
        let comments = CString::new(self.comments.replace('\0', " ")).unwrap_or_default();
        let title = CString::new(format!(
            "tetradisp frames {}..{}",
            self.request.frames.start, self.request.frames.end
        ))
        .unwrap_or_default();
        // SAFETY: NUL-terminated strings RenderDoc copies.
        unsafe {
            (self.api.set_capture_file_comments)(c_path.as_ptr(), comments.as_ptr());
            (self.api.set_capture_title)(title.as_ptr());
        }
        self.written = Some(path);
        Ok(())
    }

    /// The capture RenderDoc wrote (under its temporary name) and where it goes, or exit 2
    /// if the command drew fewer frames than were asked for.
    fn finish(&self) -> Result<(PathBuf, PathBuf)> {
        match &self.written {
            Some(p) => Ok((p.clone(), self.file.clone())),
            None => Err(Error::input(format!(
                "--capture: frames {}..{} were asked for but the command drew {} frames",
                self.request.frames.start, self.request.frames.end, self.next_frame
            ))),
        }
    }
}

fn path_cstring(p: &Path) -> Result<CString> {
    CString::new(p.as_os_str().as_encoded_bytes())
        .map_err(|_| Error::file(p, "a capture path with a NUL byte"))
}

/// Asks RenderDoc to capture the next presented frame (the viewer's capture key; RenderDoc
/// sees the viewer's presents as frame boundaries). Exit 2 without RenderDoc, as --capture.
pub fn trigger_next_presented_frame() -> Result<()> {
    let api = load_api()?;
    // SAFETY: a call without arguments on RenderDoc's table.
    unsafe { (api.trigger_capture)() };
    Ok(())
}

/// Whether RenderDoc has injected its library into this process.
pub fn renderdoc_loaded() -> bool {
    // SAFETY: dlopen with RTLD_NOLOAD only returns a library already in the process; the
    // reference it adds is released at once.
    unsafe {
        let h = libc::dlopen(
            c"librenderdoc.so".as_ptr(),
            libc::RTLD_NOW | libc::RTLD_NOLOAD,
        );
        if h.is_null() {
            return false;
        }
        libc::dlclose(h);
        true
    }
}

fn load_api() -> Result<&'static Api> {
    let lib = c"librenderdoc.so";
    // SAFETY: dlopen with RTLD_NOLOAD only returns a library already in the process.
    let handle = unsafe { libc::dlopen(lib.as_ptr(), libc::RTLD_NOW | libc::RTLD_NOLOAD) };
    if handle.is_null() {
        return Err(Error::input(format!(
            "--capture: RenderDoc is not loaded in this process; {HOW_TO_START}"
        )));
    }
    // SAFETY: looking up RenderDoc's documented entry point in its own library.
    let sym = unsafe { libc::dlsym(handle, c"RENDERDOC_GetAPI".as_ptr()) };
    if sym.is_null() {
        return Err(Error::input(
            "--capture: librenderdoc.so is loaded but has no RENDERDOC_GetAPI".to_string(),
        ));
    }
    // SAFETY: the symbol has RENDERDOC_GetAPI's documented signature.
    let get_api: GetApi = unsafe { std::mem::transmute::<*mut c_void, GetApi>(sym) };
    let mut out: *mut c_void = std::ptr::null_mut();
    // SAFETY: asks for the 1.6.0 table; on success `out` points at a static struct.
    if unsafe { get_api(API_1_6_0, &mut out) } != 1 || out.is_null() {
        return Err(Error::input(
            "--capture: this RenderDoc does not offer in-application API 1.6.0 (RenderDoc ≥ 1.23 does)"
                .to_string(),
        ));
    }
    // SAFETY: RenderDoc's API table lives as long as the library, which stays loaded.
    let api = unsafe { &*(out as *const Api) };
    let (mut a, mut b, mut c) = (0, 0, 0);
    // SAFETY: GetAPIVersion writes three ints.
    unsafe { (api.get_api_version)(&mut a, &mut b, &mut c) };
    if a != 1 || b < 6 {
        return Err(Error::input(format!(
            "--capture: RenderDoc's in-application API is {a}.{b}.{c}; 1.6 is needed"
        )));
    }
    Ok(api)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capture_requests_parse_and_refuse() {
        let r: CaptureRequest = "3".parse().unwrap();
        assert_eq!(r.frames, 3..4);
        assert_eq!(r.file, None);
        let r: CaptureRequest = "2-4:out/f.rdc".parse().unwrap();
        assert_eq!(r.frames, 2..5);
        assert_eq!(r.file, Some(PathBuf::from("out/f.rdc")));
        for bad in ["", "x", "4-2", "3:", "3:f.png", "-1"] {
            assert!(bad.parse::<CaptureRequest>().is_err(), "{bad:?}");
        }
    }
}
