//! A PyTorch state dict (`torch.save(model.state_dict(), path)`), read
//! without PyTorch.
//!
//! Since PyTorch 1.6 such a file is a zip archive of stored (uncompressed)
//! entries under one folder: `data.pkl`, a pickle of an `OrderedDict` from
//! parameter names to tensors, and one entry `data/<key>` per tensor
//! storage, the raw little-endian elements.
//!
//! `pickle.load` would run whatever callables the file names; this reader
//! runs none. It interprets the pickle opcodes a state dict uses and
//! recognises the three callables one contains (`collections.OrderedDict`,
//! `torch._utils._rebuild_tensor_v2`, `torch._utils._rebuild_parameter`);
//! any other callable is refused by name. Sizes are bounded before anything
//! is allocated, so a hostile file gets an error, not an allocation of its
//! choosing, and nothing here panics.
//!
//! The memo (pickle's back-references) holds copies, not shared objects: a
//! dictionary filled after it was memoised reads back empty. A state dict
//! never refers back to a container it fills, so this changes nothing for
//! the files this reads, and it keeps every value owned and acyclic.

use std::io::{Cursor, Read};
use std::path::Path;

/// The largest file read (a 5-joint DDPG checkpoint is about 2 MB).
pub const MAX_FILE_BYTES: u64 = 256 << 20;
/// The largest pickle or storage entry read.
const MAX_ENTRY_BYTES: u64 = 128 << 20;
/// The most values the pickle may build, counting copies from the memo.
const MAX_VALUES: usize = 1 << 20;
/// The most elements one tensor may have.
const MAX_TENSOR_ELEMENTS: usize = 1 << 26;

/// A file that is not a state dict this can read; the message says why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct TorchFileError {
    /// The file.
    pub path: String,
    /// What is wrong, naming the entry, opcode or key.
    pub message: String,
}

/// A tensor's element type, from its storage class (`torch.FloatStorage`…).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DType {
    /// `float32` (`FloatStorage`).
    F32,
    /// `float64` (`DoubleStorage`).
    F64,
    /// Any other element type, by storage class name (`LongStorage`…);
    /// its values are not decoded.
    Other(&'static str),
}

impl DType {
    fn from_storage(class: &str) -> Option<(DType, usize)> {
        Some(match class {
            "FloatStorage" => (DType::F32, 4),
            "DoubleStorage" => (DType::F64, 8),
            "HalfStorage" => (DType::Other("float16"), 2),
            "BFloat16Storage" => (DType::Other("bfloat16"), 2),
            "LongStorage" => (DType::Other("int64"), 8),
            "IntStorage" => (DType::Other("int32"), 4),
            "ShortStorage" => (DType::Other("int16"), 2),
            "CharStorage" => (DType::Other("int8"), 1),
            "ByteStorage" => (DType::Other("uint8"), 1),
            "BoolStorage" => (DType::Other("bool"), 1),
            _ => return None,
        })
    }

    /// PyTorch's name for it (`float32`, …).
    pub fn name(self) -> &'static str {
        match self {
            DType::F32 => "float32",
            DType::F64 => "float64",
            DType::Other(name) => name,
        }
    }
}

/// One tensor of the state dict.
#[derive(Debug, Clone, PartialEq)]
pub struct Tensor {
    /// The element type.
    pub dtype: DType,
    /// The shape (empty for a scalar).
    pub shape: Vec<usize>,
    /// The elements in row-major order, exactly (`float32` and `float64`
    /// widen to `f64` without rounding); empty for other element types.
    pub values: Vec<f64>,
}

/// The tensors of a state dict, in the file's order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StateDict {
    entries: Vec<(String, Tensor)>,
}

impl StateDict {
    /// Read the file at `path`: a regular file (not a FIFO or device, which
    /// could hang or never end) of at most [`MAX_FILE_BYTES`].
    pub fn read(path: &Path) -> Result<StateDict, TorchFileError> {
        let fail = |message: String| TorchFileError {
            path: path.display().to_string(),
            message,
        };
        let bytes =
            crate::files::read_bytes(path, MAX_FILE_BYTES).map_err(|e| fail(e.to_string()))?;
        StateDict::from_bytes(&bytes).map_err(fail)
    }

    /// Parse a file's bytes; the error is the message alone.
    pub fn from_bytes(bytes: &[u8]) -> Result<StateDict, String> {
        if bytes.starts_with(&[0x80]) {
            return Err(
                "a pickle without the zip archive: saved by PyTorch before 1.6 or with \
                 `_use_new_zipfile_serialization=False`; load and save it again with a \
                 newer PyTorch"
                    .into(),
            );
        }
        let mut zip = zip::ZipArchive::new(Cursor::new(bytes))
            .map_err(|e| format!("not a PyTorch file (a zip archive): {e}"))?;
        let pickle_name = (0..zip.len())
            .filter_map(|i| {
                zip.name_for_index(i)
                    .and_then(Result::ok)
                    .map(|n| n.into_owned())
            })
            .find(|n| n.ends_with("data.pkl") && n.matches('/').count() <= 1)
            .ok_or("not a PyTorch file: the archive has no `data.pkl`")?;
        let folder = pickle_name.trim_end_matches("data.pkl").to_owned();
        if let Some(order) = read_entry(&mut zip, &format!("{folder}byteorder"), true)? {
            if order != b"little" {
                return Err(format!(
                    "`{folder}byteorder` says {:?}; only little-endian files are read",
                    String::from_utf8_lossy(&order)
                ));
            }
        }
        let pickle = read_entry(&mut zip, &pickle_name, false)?.unwrap_or_default();
        let root = Unpickler::new(&pickle)
            .run()
            .map_err(|e| format!("`{pickle_name}`: {e}"))?;
        let Value::Dict(items) = root else {
            return Err(format!(
                "`{pickle_name}` holds {}, not a state dict (a dictionary of tensors)",
                root.kind()
            ));
        };
        let mut storages: Vec<(String, Vec<u8>)> = Vec::new();
        let mut entries = Vec::new();
        for (key, value) in items {
            let (Value::Str(name), Value::Tensor(t)) = (key, value) else {
                continue;
            };
            let data = match storages.iter().position(|(k, _)| *k == t.storage.key) {
                Some(i) => &storages[i].1,
                None => {
                    let entry = format!("{folder}data/{}", t.storage.key);
                    let data = read_entry(&mut zip, &entry, false)?.unwrap_or_default();
                    storages.push((t.storage.key.clone(), data));
                    &storages[storages.len() - 1].1
                }
            };
            let tensor = t
                .materialise(data)
                .map_err(|e| format!("key `{name}`: {e}"))?;
            entries.push((name, tensor));
        }
        Ok(StateDict { entries })
    }

    /// The tensor called `name`.
    pub fn get(&self, name: &str) -> Option<&Tensor> {
        self.entries.iter().find(|(k, _)| k == name).map(|(_, t)| t)
    }

    /// Every name, in the file's order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.entries.iter().map(|(k, _)| k.as_str())
    }

    /// The number of tensors.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether there are no tensors.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

/// Interpret `bytes` as a state dict's pickle alone and discard what it
/// builds: the fuzz target's way into the pickle machine, which random
/// bytes seldom reach through a zip archive's checksums.
pub fn check_pickle(bytes: &[u8]) -> Result<(), String> {
    Unpickler::new(bytes).run().map(drop)
}

/// The bytes of entry `name`; `None` if it is absent and `optional`.
fn read_entry(
    zip: &mut zip::ZipArchive<Cursor<&[u8]>>,
    name: &str,
    optional: bool,
) -> Result<Option<Vec<u8>>, String> {
    let mut entry = match zip.by_name(name) {
        Ok(entry) => entry,
        Err(zip::result::ZipError::FileNotFound) if optional => return Ok(None),
        Err(e) => return Err(format!("entry `{name}`: {e}")),
    };
    if entry.size() > MAX_ENTRY_BYTES {
        return Err(format!(
            "entry `{name}` is {} bytes, more than {MAX_ENTRY_BYTES}",
            entry.size()
        ));
    }
    let mut bytes = Vec::new();
    // The zip reader checks the entry's CRC-32 as it reaches the end.
    (&mut entry)
        .take(MAX_ENTRY_BYTES)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("entry `{name}`: {e}"))?;
    Ok(Some(bytes))
}

/// A storage a tensor views: `data/<key>`, `numel` elements of `dtype`.
#[derive(Debug, Clone, PartialEq)]
struct Storage {
    dtype: DType,
    element_bytes: usize,
    key: String,
    numel: usize,
}

/// A tensor as the pickle describes it: a strided view of a storage.
#[derive(Debug, Clone, PartialEq)]
struct TensorView {
    storage: Storage,
    offset: usize,
    shape: Vec<usize>,
    stride: Vec<usize>,
}

impl TensorView {
    /// The elements, gathered from the storage's bytes.
    fn materialise(&self, data: &[u8]) -> Result<Tensor, String> {
        let s = &self.storage;
        if (data.len() as u128) < s.numel as u128 * s.element_bytes as u128 {
            return Err(format!(
                "storage `data/{}` has {} bytes, fewer than its {} elements of {}",
                s.key,
                data.len(),
                s.numel,
                s.dtype.name()
            ));
        }
        let mut count: usize = 1;
        let mut last = self.offset;
        for (&n, &st) in self.shape.iter().zip(&self.stride) {
            count = count.checked_mul(n).ok_or("its shape overflows")?;
            if n > 0 {
                last = (n - 1)
                    .checked_mul(st)
                    .and_then(|d| last.checked_add(d))
                    .ok_or("its strides overflow")?;
            }
        }
        if count > MAX_TENSOR_ELEMENTS {
            return Err(format!("{count} elements, more than {MAX_TENSOR_ELEMENTS}"));
        }
        if count > 0 && last >= s.numel {
            return Err(format!(
                "its view reaches element {last} of a storage of {}",
                s.numel
            ));
        }
        let decode = |i: usize| -> f64 {
            let at = i * s.element_bytes;
            match s.dtype {
                DType::F32 => {
                    let mut b = [0u8; 4];
                    b.copy_from_slice(&data[at..at + 4]);
                    f64::from(f32::from_le_bytes(b))
                }
                DType::F64 => {
                    let mut b = [0u8; 8];
                    b.copy_from_slice(&data[at..at + 8]);
                    f64::from_le_bytes(b)
                }
                DType::Other(_) => 0.0,
            }
        };
        let mut values = Vec::new();
        if matches!(s.dtype, DType::F32 | DType::F64) && count > 0 {
            values.reserve(count);
            // Row-major walk over the index space: the last index moves fastest.
            let mut index = vec![0usize; self.shape.len()];
            for _ in 0..count {
                let at = self.offset
                    + index
                        .iter()
                        .zip(&self.stride)
                        .map(|(i, st)| i * st)
                        .sum::<usize>();
                values.push(decode(at));
                for d in (0..index.len()).rev() {
                    index[d] += 1;
                    if index[d] < self.shape[d] {
                        break;
                    }
                    index[d] = 0;
                }
            }
        }
        Ok(Tensor {
            dtype: s.dtype,
            shape: self.shape.clone(),
            values,
        })
    }
}

/// A value on the pickle machine's stack.
#[derive(Debug, Clone, PartialEq)]
enum Value {
    Mark,
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Tuple(Vec<Value>),
    List(Vec<Value>),
    Dict(Vec<(Value, Value)>),
    Global(String, String),
    Storage(Storage),
    Tensor(TensorView),
}

impl Value {
    fn kind(&self) -> &'static str {
        match self {
            Value::Mark => "a mark",
            Value::None => "None",
            Value::Bool(_) => "a bool",
            Value::Int(_) => "an int",
            Value::Float(_) => "a float",
            Value::Str(_) => "a string",
            Value::Tuple(_) => "a tuple",
            Value::List(_) => "a list",
            Value::Dict(_) => "a dictionary",
            Value::Global(_, _) => "a class",
            Value::Storage(_) => "a storage",
            Value::Tensor(_) => "a tensor",
        }
    }

    /// Values in this one, itself included: the cost of copying it.
    fn size(&self) -> usize {
        1 + match self {
            Value::Tuple(v) | Value::List(v) => v.iter().map(Value::size).sum(),
            Value::Dict(v) => v.iter().map(|(k, x)| k.size() + x.size()).sum(),
            _ => 0,
        }
    }

    fn index(&self) -> Result<usize, String> {
        match self {
            Value::Int(i) => usize::try_from(*i).map_err(|_| format!("a negative size {i}")),
            v => Err(format!("{} where a size belongs", v.kind())),
        }
    }

    fn indices(&self) -> Result<Vec<usize>, String> {
        match self {
            Value::Tuple(v) => v.iter().map(Value::index).collect(),
            v => Err(format!("{} where a shape belongs", v.kind())),
        }
    }
}

/// The pickle machine: a stack, its marks and the memo.
struct Unpickler<'a> {
    bytes: &'a [u8],
    at: usize,
    stack: Vec<Value>,
    memo: std::collections::HashMap<u32, Value>,
    built: usize,
}

impl<'a> Unpickler<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Unpickler {
            bytes,
            at: 0,
            stack: Vec::new(),
            memo: std::collections::HashMap::new(),
            built: 0,
        }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or("the pickle ends in the middle of an opcode")?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }

    fn le<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let mut b = [0u8; N];
        b.copy_from_slice(self.take(N)?);
        Ok(b)
    }

    fn line(&mut self) -> Result<String, String> {
        let rest = &self.bytes[self.at..];
        let n = rest
            .iter()
            .position(|&b| b == b'\n')
            .ok_or("a GLOBAL opcode without its newline")?;
        let s = std::str::from_utf8(&rest[..n])
            .map_err(|_| "a GLOBAL name that is not UTF-8".to_string())?
            .to_owned();
        self.at += n + 1;
        Ok(s)
    }

    fn text(&mut self, n: usize) -> Result<Value, String> {
        let b = self.take(n)?;
        Ok(Value::Str(
            std::str::from_utf8(b)
                .map_err(|_| "a string that is not UTF-8".to_string())?
                .to_owned(),
        ))
    }

    fn push(&mut self, v: Value) -> Result<(), String> {
        self.built += v.size();
        if self.built > MAX_VALUES {
            return Err(format!("more than {MAX_VALUES} values: not a state dict"));
        }
        self.stack.push(v);
        Ok(())
    }

    fn pop(&mut self) -> Result<Value, String> {
        match self.stack.pop() {
            Some(Value::Mark) | None => Err("an opcode found too few values on the stack".into()),
            Some(v) => Ok(v),
        }
    }

    fn top(&mut self) -> Result<&mut Value, String> {
        match self.stack.last_mut() {
            Some(Value::Mark) | None => Err("an opcode found no value on the stack".into()),
            Some(v) => Ok(v),
        }
    }

    /// The values above the topmost mark, which is removed.
    fn pop_mark(&mut self) -> Result<Vec<Value>, String> {
        let m = self
            .stack
            .iter()
            .rposition(|v| *v == Value::Mark)
            .ok_or("an opcode needs a MARK that is not there")?;
        let items = self.stack.split_off(m + 1);
        self.stack.pop();
        Ok(items)
    }

    fn memo_put(&mut self, key: u32) -> Result<(), String> {
        let v = self.top()?.clone();
        self.memo.insert(key, v);
        Ok(())
    }

    fn memo_get(&mut self, key: u32) -> Result<(), String> {
        let v = self
            .memo
            .get(&key)
            .cloned()
            .ok_or_else(|| format!("a back-reference to memo {key}, which was never stored"))?;
        self.push(v)
    }

    fn set_items(&mut self, items: Vec<Value>) -> Result<(), String> {
        if items.len() % 2 != 0 {
            return Err("SETITEMS with a key but no value".into());
        }
        let Value::Dict(d) = self.top()? else {
            return Err("SETITEM on something that is not a dictionary".into());
        };
        let mut it = items.into_iter();
        while let (Some(k), Some(v)) = (it.next(), it.next()) {
            match d.iter_mut().find(|(key, _)| *key == k) {
                Some(slot) => slot.1 = v,
                None => d.push((k, v)),
            }
        }
        Ok(())
    }

    fn run(mut self) -> Result<Value, String> {
        loop {
            let at = self.at;
            let op = self.u8()?;
            let step = self.op(op);
            match step {
                Ok(true) => {}
                Ok(false) => break,
                Err(e) => return Err(format!("at byte {at} (opcode 0x{op:02x}): {e}")),
            }
        }
        let v = self.pop()?;
        if !self.stack.is_empty() {
            return Err("values left on the stack at STOP".into());
        }
        Ok(v)
    }

    /// Carry out one opcode; `false` at STOP.
    fn op(&mut self, op: u8) -> Result<bool, String> {
        match op {
            0x80 => {
                let proto = self.u8()?;
                if proto > 5 {
                    return Err(format!("pickle protocol {proto}"));
                }
            }
            0x95 => {
                self.take(8)?;
            }
            b'.' => return Ok(false),
            b'(' => self.stack.push(Value::Mark),
            b'N' => self.push(Value::None)?,
            0x88 => self.push(Value::Bool(true))?,
            0x89 => self.push(Value::Bool(false))?,
            b'K' => {
                let v = self.u8()?;
                self.push(Value::Int(v.into()))?
            }
            b'M' => {
                let v = u16::from_le_bytes(self.le()?);
                self.push(Value::Int(v.into()))?
            }
            b'J' => {
                let v = i32::from_le_bytes(self.le()?);
                self.push(Value::Int(v.into()))?
            }
            0x8a => {
                let n = usize::from(self.u8()?);
                if n > 8 {
                    return Err(format!("an integer of {n} bytes"));
                }
                let b = self.take(n)?;
                let mut full = [0u8; 8];
                full[..n].copy_from_slice(b);
                if n > 0 && b[n - 1] & 0x80 != 0 {
                    full[n..].fill(0xff);
                }
                self.push(Value::Int(i64::from_le_bytes(full)))?
            }
            b'G' => {
                let v = f64::from_be_bytes(self.le()?);
                self.push(Value::Float(v))?
            }
            b'X' => {
                let n = u32::from_le_bytes(self.le()?) as usize;
                let v = self.text(n)?;
                self.push(v)?
            }
            0x8c => {
                let n = usize::from(self.u8()?);
                let v = self.text(n)?;
                self.push(v)?
            }
            b'c' => {
                let module = self.line()?;
                let name = self.line()?;
                self.push(Value::Global(module, name))?
            }
            0x93 => {
                let (name, module) = (self.pop()?, self.pop()?);
                let (Value::Str(module), Value::Str(name)) = (module, name) else {
                    return Err("STACK_GLOBAL without two strings".into());
                };
                self.push(Value::Global(module, name))?
            }
            b'q' => {
                let k = self.u8()?;
                self.memo_put(k.into())?
            }
            b'r' => {
                let k = u32::from_le_bytes(self.le()?);
                self.memo_put(k)?
            }
            0x94 => {
                let k = u32::try_from(self.memo.len()).map_err(|_| "memo overflow")?;
                self.memo_put(k)?
            }
            b'h' => {
                let k = self.u8()?;
                self.memo_get(k.into())?
            }
            b'j' => {
                let k = u32::from_le_bytes(self.le()?);
                self.memo_get(k)?
            }
            b')' => self.push(Value::Tuple(Vec::new()))?,
            b't' => {
                let items = self.pop_mark()?;
                self.stack.push(Value::Tuple(items));
            }
            0x85..=0x87 => {
                let n = usize::from(op - 0x84);
                let mut items = Vec::with_capacity(n);
                for _ in 0..n {
                    items.push(self.pop()?);
                }
                items.reverse();
                self.stack.push(Value::Tuple(items));
            }
            b']' => self.push(Value::List(Vec::new()))?,
            b'}' => self.push(Value::Dict(Vec::new()))?,
            b'a' => {
                let v = self.pop()?;
                let Value::List(l) = self.top()? else {
                    return Err("APPEND to something that is not a list".into());
                };
                l.push(v);
            }
            b'e' => {
                let items = self.pop_mark()?;
                let Value::List(l) = self.top()? else {
                    return Err("APPENDS to something that is not a list".into());
                };
                l.extend(items);
            }
            b's' => {
                let v = self.pop()?;
                let k = self.pop()?;
                self.set_items(vec![k, v])?
            }
            b'u' => {
                let items = self.pop_mark()?;
                self.set_items(items)?
            }
            b'Q' => {
                let pid = self.pop()?;
                let storage = persistent_storage(pid)?;
                self.stack.push(Value::Storage(storage));
            }
            b'R' => {
                let args = self.pop()?;
                let callable = self.pop()?;
                let v = reduce(callable, args)?;
                self.stack.push(v);
            }
            b'b' => {
                // The state set on an object: a state dict's `_metadata`
                // (module versions), which says nothing about the tensors.
                let _state = self.pop()?;
                match self.top()? {
                    Value::Dict(_) | Value::Tensor(_) => {}
                    v => return Err(format!("BUILD on {}", v.kind())),
                }
            }
            _ => return Err("an opcode a state dict does not use".into()),
        }
        Ok(true)
    }
}

/// A persistent id: `('storage', torch.<Type>Storage, key, location, numel)`.
fn persistent_storage(pid: Value) -> Result<Storage, String> {
    let Value::Tuple(items) = pid else {
        return Err(format!("a persistent id that is {}", pid.kind()));
    };
    match items.as_slice() {
        [Value::Str(tag), Value::Global(module, class), Value::Str(key), Value::Str(_location), numel]
            if tag == "storage" && module == "torch" =>
        {
            let (dtype, element_bytes) = DType::from_storage(class)
                .ok_or_else(|| format!("an unknown storage class `torch.{class}`"))?;
            if key.contains(['/', '\\']) || key.contains("..") {
                return Err(format!("a storage key `{key}` that is not a plain name"));
            }
            Ok(Storage {
                dtype,
                element_bytes,
                key: key.clone(),
                numel: numel.index()?,
            })
        }
        _ => Err("a persistent id that is not a tensor storage".into()),
    }
}

/// Apply one of the callables a state dict uses; refuse any other.
fn reduce(callable: Value, args: Value) -> Result<Value, String> {
    let Value::Global(module, name) = callable else {
        return Err(format!("REDUCE calling {}", callable.kind()));
    };
    let Value::Tuple(args) = args else {
        return Err(format!("`{module}.{name}` called with {}", args.kind()));
    };
    match (module.as_str(), name.as_str(), args.as_slice()) {
        ("collections", "OrderedDict", []) => Ok(Value::Dict(Vec::new())),
        ("torch._utils", "_rebuild_tensor_v2", [Value::Storage(s), offset, shape, stride, ..])
            if (6..=7).contains(&args.len()) =>
        {
            let (shape, stride) = (shape.indices()?, stride.indices()?);
            if shape.len() != stride.len() {
                return Err(format!(
                    "a tensor of shape {shape:?} with strides {stride:?}"
                ));
            }
            Ok(Value::Tensor(TensorView {
                storage: s.clone(),
                offset: offset.index()?,
                shape,
                stride,
            }))
        }
        (
            "torch._utils",
            "_rebuild_parameter" | "_rebuild_parameter_with_state",
            [t @ Value::Tensor(_), ..],
        ) => Ok(t.clone()),
        _ => Err(format!(
            "the file calls `{module}.{name}`, which a state dict of tensors does not use; \
             it is not run"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hostile_pickles_are_errors() {
        // An os.system call, as `pickle.load` would run it.
        let evil = b"\x80\x02cos\nsystem\nX\x02\x00\x00\x00lsR.";
        let e = Unpickler::new(evil).run().unwrap_err();
        assert!(e.contains("`os.system`"), "{e}");
        // Truncated, unbalanced, unknown opcodes: errors, never panics.
        for bytes in [
            &b"\x80"[..],
            b"(t",
            b"s.",
            b"h\x05.",
            b"\xff",
            b"X\xff\xff\xff\xff",
            b"}",
        ] {
            assert!(Unpickler::new(bytes).run().is_err(), "{bytes:?}");
        }
        // A billion copies through the memo are refused, not allocated.
        let mut bomb = b"\x80\x02]q\x00".to_vec();
        for _ in 0..40 {
            bomb.extend_from_slice(b"h\x00h\x00\x86q\x00");
        }
        bomb.push(b'.');
        assert!(Unpickler::new(&bomb).run().unwrap_err().contains("values"));
    }

    #[test]
    fn strided_views_gather_in_row_major_order() {
        let data: Vec<u8> = (0..6).flat_map(|i| (i as f32).to_le_bytes()).collect();
        let storage = Storage {
            dtype: DType::F32,
            element_bytes: 4,
            key: "0".into(),
            numel: 6,
        };
        // A transposed 2x3: shape (3, 2), strides (1, 3).
        let t = TensorView {
            storage: storage.clone(),
            offset: 0,
            shape: vec![3, 2],
            stride: vec![1, 3],
        };
        assert_eq!(
            t.materialise(&data).unwrap().values,
            [0.0, 3.0, 1.0, 4.0, 2.0, 5.0]
        );
        let outside = TensorView {
            offset: 5,
            shape: vec![2],
            stride: vec![1],
            storage,
        };
        assert!(outside.materialise(&data).unwrap_err().contains("reaches"));
    }
}
