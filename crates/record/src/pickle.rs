//! A restricted reader of Python pickles, for the object arrays of `.npz` demo files.
//!
//! `np.save` stores an array of Python objects (dtype `O`, what `np.savez` makes of lists of
//! dicts) as a pickle of the whole `numpy.ndarray`. Unpickling normally executes code: every
//! `GLOBAL` opcode imports an arbitrary callable and `REDUCE` calls it. This module never
//! imports or calls anything. It interprets the opcodes of pickle protocols 2 to 5 (the
//! opcode set is specified in CPython's `Lib/pickletools.py`) over a data model of plain
//! values, and recognises exactly these globals, each replaced by a pure function written
//! here:
//!
//! | global | what it builds |
//! |---|---|
//! | `numpy.core.multiarray._reconstruct`, `numpy._core.multiarray._reconstruct` | an empty array, filled by the following `BUILD` |
//! | `numpy.ndarray` | the array type, only as `_reconstruct`'s first argument |
//! | `numpy.dtype` | a dtype (`'f8'`, `'i4'`, `'b1'`, `'O8'`, …); `BUILD` sets its byte order |
//! | `numpy.core.multiarray.scalar`, `numpy._core.multiarray.scalar` | a numpy scalar (`np.float32(1.0)`), read as a number |
//! | `_codecs.encode` with `'latin1'` | bytes, as protocol 2 (numpy < 1.17) writes them |
//! | `collections.OrderedDict` | a dict |
//!
//! Any other global (a class, `os.system`, `builtins.eval`, …) is refused with
//! [`PickleError::Global`], which names it. Values are dicts, lists, tuples, strings, bytes,
//! integers up to 64 bits, floats, bools, `None` and numeric or object arrays.
//!
//! Bounds: every object the interpreter creates costs at least one opcode byte, so the
//! number of objects is bounded by the input length; memo indices go into a map (never a
//! vector sized by an index); lengths in the input are checked against the bytes left before
//! anything is allocated; array shapes must match their data exactly; and the conversion to
//! the returned tree, which may visit a memoised object many times, stops after
//! [`MAX_NODES_PER_BYTE`] nodes per input byte (plus a small allowance), and at a nesting
//! depth of [`MAX_DEPTH`]. Bytes after the `STOP` opcode are refused.

use std::collections::HashMap;
use std::fmt;
use std::rc::Rc;

/// How many nodes the returned tree may have per byte of pickle (memo references make a
/// tree larger than its pickle; dtypes shared by every array are the usual case).
pub const MAX_NODES_PER_BYTE: usize = 4;
/// Nodes allowed on top of [`MAX_NODES_PER_BYTE`] times the input length.
const NODE_ALLOWANCE: usize = 1024;
/// Deepest nesting of containers accepted.
pub const MAX_DEPTH: usize = 64;

/// Why a pickle was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum PickleError {
    /// A global outside the whitelist of the module documentation.
    Global {
        /// The Python module of the global.
        module: String,
        /// The global's name within the module.
        name: String,
    },
    /// An opcode this reader does not interpret (protocol 0/1 text opcodes, out-of-band
    /// buffers, persistent ids, extensions, …).
    Opcode {
        /// The opcode byte.
        opcode: u8,
        /// Byte offset of the opcode in the pickle stream.
        offset: usize,
    },
    /// The bytes end inside an opcode or before `STOP`.
    Truncated {
        /// Byte offset at which the stream ended.
        offset: usize,
    },
    /// Bytes follow the `STOP` opcode.
    Trailing {
        /// Byte offset of the `STOP` opcode.
        offset: usize,
        /// Bytes left after it.
        extra: usize,
    },
    /// The opcodes are well formed but do not make sense together (a `REDUCE` of a
    /// non-callable, a `SETITEMS` on a list, a bad array state, …).
    Invalid {
        /// Byte offset of the opcode that failed.
        offset: usize,
        /// What is wrong with its operands or the stack.
        detail: String,
    },
    /// The tree would exceed the node budget or the nesting depth.
    TooLarge {
        /// Which size exceeds the reader's bound, and the bound.
        detail: String,
    },
}

impl fmt::Display for PickleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PickleError::Global { module, name } => write!(
                f,
                "pickle names `{module}.{name}`, which is refused: only numpy arrays, dtypes and \
                 scalars, dicts, lists, tuples, strings, numbers, bools and None are read, and a \
                 pickle is never executed"
            ),
            PickleError::Opcode { opcode, offset } => write!(
                f,
                "pickle opcode 0x{opcode:02x} at byte {offset} is not supported by this restricted reader"
            ),
            PickleError::Truncated { offset } => {
                write!(f, "pickle ends early (at byte {offset})")
            }
            PickleError::Trailing { offset, extra } => write!(
                f,
                "{extra} trailing bytes after the pickle's STOP at byte {offset}"
            ),
            PickleError::Invalid { offset, detail } => {
                write!(f, "pickle at byte {offset}: {detail}")
            }
            PickleError::TooLarge { detail } => write!(f, "pickle too large: {detail}"),
        }
    }
}

impl std::error::Error for PickleError {}

/// Element type of an array.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementKind {
    /// Booleans (`b1`).
    Bool,
    /// Signed integers (`i1` .. `i8`).
    Int,
    /// Unsigned integers (`u1` .. `u8`).
    Uint,
    /// IEEE floats (`f2` .. `f8`).
    Float,
    /// Pickled Python objects (`O`).
    Object,
}

/// A numpy dtype as far as this reader needs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dtype {
    /// The element kind.
    pub kind: ElementKind,
    /// Bytes per element (8 for object arrays, a pointer).
    pub size: usize,
    /// Whether multi-byte elements are stored big-endian (`>`).
    pub big_endian: bool,
}

impl Dtype {
    fn parse(descr: &str) -> Option<Dtype> {
        let (kind, size) = match descr {
            "?" | "b1" => (ElementKind::Bool, 1),
            "O" | "O4" | "O8" => (ElementKind::Object, 8),
            _ => {
                let (letter, digits) = descr.split_at(1);
                let size: usize = digits.parse().ok()?;
                let kind = match letter {
                    "f" if matches!(size, 2 | 4 | 8) => ElementKind::Float,
                    "i" if matches!(size, 1 | 2 | 4 | 8) => ElementKind::Int,
                    "u" if matches!(size, 1 | 2 | 4 | 8) => ElementKind::Uint,
                    _ => return None,
                };
                (kind, size)
            }
        };
        Some(Dtype {
            kind,
            size,
            big_endian: false,
        })
    }

    /// Decodes one element of a numeric dtype (`bytes.len() == self.size`).
    fn decode(&self, bytes: &[u8]) -> f64 {
        let mut buf = [0u8; 8];
        buf[..bytes.len()].copy_from_slice(bytes);
        if self.big_endian {
            buf[..bytes.len()].reverse();
        }
        let s = self.size;
        match self.kind {
            ElementKind::Bool => f64::from(u8::from(buf[0] != 0)),
            ElementKind::Float => match s {
                2 => half_to_f64(u16::from_le_bytes([buf[0], buf[1]])),
                4 => f64::from(f32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]])),
                _ => f64::from_le_bytes(buf),
            },
            ElementKind::Int => {
                let shift = 64 - 8 * s as u32;
                ((i64::from_le_bytes(buf) << shift) >> shift) as f64
            }
            ElementKind::Uint => u64::from_le_bytes(buf) as f64,
            ElementKind::Object => f64::NAN,
        }
    }
}

/// IEEE 754 binary16 to f64.
fn half_to_f64(bits: u16) -> f64 {
    let sign = if bits & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exponent = i32::from((bits >> 10) & 0x1f);
    let fraction = f64::from(bits & 0x3ff);
    match exponent {
        0 => sign * fraction * 2f64.powi(-24),
        31 if fraction == 0.0 => sign * f64::INFINITY,
        31 => f64::NAN,
        _ => sign * (1.0 + fraction / 1024.0) * 2f64.powi(exponent - 15),
    }
}

/// A numpy array read from a pickle.
#[derive(Debug, Clone, PartialEq)]
pub enum ArrayData {
    /// Numeric elements in C order, converted to `f64`.
    Numeric(Vec<f64>),
    /// Object elements in C order.
    Object(Vec<Value>),
}

/// A numpy array: shape and elements.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    /// Dimensions, outermost first.
    pub shape: Vec<usize>,
    /// Element type as the `.npy` header gives it.
    pub dtype: Dtype,
    /// The elements in C order.
    pub data: ArrayData,
}

/// A value read from a pickle.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// Python's `None`.
    None,
    /// A `bool`.
    Bool(bool),
    /// An `int` that fits 64 bits.
    Int(i64),
    /// A `float`.
    Float(f64),
    /// A `str`.
    Str(String),
    /// A `bytes` object.
    Bytes(Vec<u8>),
    /// A `list`.
    List(Vec<Value>),
    /// A `tuple`.
    Tuple(Vec<Value>),
    /// Key/value pairs in insertion order.
    Dict(Vec<(Value, Value)>),
    /// A NumPy array (shared, as pickle memoisation may reference it twice).
    Array(Rc<Array>),
}

impl Value {
    /// The number this value holds (bools and integers included), if it is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Bool(b) => Some(f64::from(u8::from(*b))),
            Value::Int(i) => Some(*i as f64),
            Value::Float(f) => Some(*f),
            Value::Array(a) if a.shape.is_empty() => match &a.data {
                ArrayData::Numeric(v) => v.first().copied(),
                ArrayData::Object(v) => v.first().and_then(Value::as_f64),
            },
            _ => None,
        }
    }

    /// The value stored under the string key `key`, if this is a dict that has it.
    pub fn get(&self, key: &str) -> Option<&Value> {
        match self {
            Value::Dict(pairs) => pairs
                .iter()
                .find(|(k, _)| matches!(k, Value::Str(s) if s == key))
                .map(|(_, v)| v),
            _ => None,
        }
    }

    /// A short name of the value's type, for error messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Value::None => "None",
            Value::Bool(_) => "bool",
            Value::Int(_) => "int",
            Value::Float(_) => "float",
            Value::Str(_) => "str",
            Value::Bytes(_) => "bytes",
            Value::List(_) => "list",
            Value::Tuple(_) => "tuple",
            Value::Dict(_) => "dict",
            Value::Array(_) => "ndarray",
        }
    }
}

/// The whitelisted callables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Callable {
    Reconstruct,
    NdarrayType,
    Dtype,
    Scalar,
    CodecsEncode,
    OrderedDict,
}

/// An object of the interpreter's heap.
#[derive(Debug, Clone)]
enum Obj {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Bytes(Vec<u8>),
    List(Vec<usize>),
    Tuple(Vec<usize>),
    Dict(Vec<(usize, usize)>),
    Callable(Callable),
    /// A dtype; `BUILD` may still set its byte order.
    Dtype(Dtype),
    /// An array made by `_reconstruct`, waiting for its `BUILD` state.
    PendingArray,
    /// A built array: shape, dtype and either raw bytes or object ids.
    Array {
        shape: Vec<usize>,
        dtype: Dtype,
        raw: Option<Vec<u8>>,
        objects: Vec<usize>,
    },
}

/// What sits on the interpreter's stack.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Slot {
    Mark,
    Obj(usize),
}

struct Machine<'a> {
    bytes: &'a [u8],
    pos: usize,
    heap: Vec<Obj>,
    stack: Vec<Slot>,
    memo: HashMap<u32, usize>,
}

mod op {
    pub const MARK: u8 = b'(';
    pub const STOP: u8 = b'.';
    pub const POP: u8 = b'0';
    pub const POP_MARK: u8 = b'1';
    pub const DUP: u8 = b'2';
    pub const BINFLOAT: u8 = b'G';
    pub const BININT: u8 = b'J';
    pub const BININT1: u8 = b'K';
    pub const BININT2: u8 = b'M';
    pub const NONE: u8 = b'N';
    pub const BINUNICODE: u8 = b'X';
    pub const APPEND: u8 = b'a';
    pub const BUILD: u8 = b'b';
    pub const GLOBAL: u8 = b'c';
    pub const EMPTY_DICT: u8 = b'}';
    pub const APPENDS: u8 = b'e';
    pub const BINGET: u8 = b'h';
    pub const LONG_BINGET: u8 = b'j';
    pub const EMPTY_LIST: u8 = b']';
    pub const BINPUT: u8 = b'q';
    pub const LONG_BINPUT: u8 = b'r';
    pub const SETITEM: u8 = b's';
    pub const TUPLE: u8 = b't';
    pub const EMPTY_TUPLE: u8 = b')';
    pub const SETITEMS: u8 = b'u';
    pub const REDUCE: u8 = b'R';
    pub const PROTO: u8 = 0x80;
    pub const NEWOBJ: u8 = 0x81;
    pub const TUPLE1: u8 = 0x85;
    pub const TUPLE2: u8 = 0x86;
    pub const TUPLE3: u8 = 0x87;
    pub const NEWTRUE: u8 = 0x88;
    pub const NEWFALSE: u8 = 0x89;
    pub const LONG1: u8 = 0x8a;
    pub const LONG4: u8 = 0x8b;
    pub const BINBYTES: u8 = b'B';
    pub const SHORT_BINBYTES: u8 = b'C';
    pub const SHORT_BINUNICODE: u8 = 0x8c;
    pub const BINUNICODE8: u8 = 0x8d;
    pub const BINBYTES8: u8 = 0x8e;
    pub const EMPTY_SET: u8 = 0x8f;
    pub const STACK_GLOBAL: u8 = 0x93;
    pub const MEMOIZE: u8 = 0x94;
    pub const FRAME: u8 = 0x95;
    pub const BYTEARRAY8: u8 = 0x96;
}

impl<'a> Machine<'a> {
    fn invalid(&self, detail: impl Into<String>) -> PickleError {
        PickleError::Invalid {
            offset: self.pos,
            detail: detail.into(),
        }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], PickleError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&end| end <= self.bytes.len())
            .ok_or(PickleError::Truncated {
                offset: self.bytes.len(),
            })?;
        let slice = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(slice)
    }

    fn u8(&mut self) -> Result<u8, PickleError> {
        Ok(self.take(1)?[0])
    }

    fn u16(&mut self) -> Result<u16, PickleError> {
        let b = self.take(2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }

    fn u32(&mut self) -> Result<u32, PickleError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn u64_len(&mut self) -> Result<usize, PickleError> {
        let b = self.take(8)?;
        let n = u64::from_le_bytes(b.try_into().expect("8 bytes"));
        usize::try_from(n).map_err(|_| PickleError::Truncated {
            offset: self.bytes.len(),
        })
    }

    fn line(&mut self) -> Result<&'a str, PickleError> {
        let rest = &self.bytes[self.pos..];
        let end = rest.iter().position(|&b| b == b'\n').ok_or({
            PickleError::Truncated {
                offset: self.bytes.len(),
            }
        })?;
        let text = std::str::from_utf8(&rest[..end])
            .map_err(|_| self.invalid("GLOBAL name is not UTF-8"))?;
        self.pos += end + 1;
        Ok(text)
    }

    fn alloc(&mut self, obj: Obj) -> usize {
        self.heap.push(obj);
        self.heap.len() - 1
    }

    fn push(&mut self, obj: Obj) {
        let id = self.alloc(obj);
        self.stack.push(Slot::Obj(id));
    }

    fn pop(&mut self) -> Result<usize, PickleError> {
        match self.stack.pop() {
            Some(Slot::Obj(id)) => Ok(id),
            Some(Slot::Mark) => Err(self.invalid("an object was expected, found a MARK")),
            None => Err(self.invalid("stack underflow")),
        }
    }

    fn top(&self) -> Result<usize, PickleError> {
        match self.stack.last() {
            Some(Slot::Obj(id)) => Ok(*id),
            _ => Err(self.invalid("an object was expected on the stack")),
        }
    }

    /// Pops everything down to the topmost MARK (which is removed too).
    fn pop_mark(&mut self) -> Result<Vec<usize>, PickleError> {
        let mark = self
            .stack
            .iter()
            .rposition(|s| *s == Slot::Mark)
            .ok_or_else(|| self.invalid("no MARK on the stack"))?;
        let items = self.stack[mark + 1..]
            .iter()
            .map(|s| match s {
                Slot::Obj(id) => *id,
                Slot::Mark => unreachable!("rposition found the topmost mark"),
            })
            .collect();
        self.stack.truncate(mark);
        Ok(items)
    }

    fn str_of(&self, id: usize) -> Option<&str> {
        match &self.heap[id] {
            Obj::Str(s) => Some(s),
            _ => None,
        }
    }

    fn global(&mut self, module: &str, name: &str) -> Result<(), PickleError> {
        let callable = match (module, name) {
            ("numpy.core.multiarray" | "numpy._core.multiarray", "_reconstruct") => {
                Callable::Reconstruct
            }
            ("numpy", "ndarray") => Callable::NdarrayType,
            ("numpy", "dtype") => Callable::Dtype,
            ("numpy.core.multiarray" | "numpy._core.multiarray", "scalar") => Callable::Scalar,
            ("_codecs", "encode") => Callable::CodecsEncode,
            ("collections", "OrderedDict") => Callable::OrderedDict,
            _ => {
                return Err(PickleError::Global {
                    module: module.to_string(),
                    name: name.to_string(),
                });
            }
        };
        self.push(Obj::Callable(callable));
        Ok(())
    }

    fn tuple_items(&self, id: usize) -> Result<Vec<usize>, PickleError> {
        match &self.heap[id] {
            Obj::Tuple(items) => Ok(items.clone()),
            _ => Err(self.invalid("call arguments are not a tuple")),
        }
    }

    fn reduce(&mut self, callable: usize, args: usize) -> Result<Obj, PickleError> {
        let Obj::Callable(callable) = self.heap[callable] else {
            return Err(self.invalid("REDUCE of an object that is not a whitelisted callable"));
        };
        let args = self.tuple_items(args)?;
        match callable {
            Callable::Reconstruct => {
                let ok = args.len() == 3
                    && matches!(self.heap[args[0]], Obj::Callable(Callable::NdarrayType));
                if !ok {
                    return Err(
                        self.invalid("_reconstruct expects (numpy.ndarray, shape, typecode)")
                    );
                }
                Ok(Obj::PendingArray)
            }
            Callable::Dtype => {
                let descr = args
                    .first()
                    .and_then(|&id| self.str_of(id))
                    .ok_or_else(|| self.invalid("numpy.dtype expects a type string"))?;
                let dtype = Dtype::parse(descr).ok_or_else(|| {
                    self.invalid(format!(
                        "dtype `{descr}` is not read (only bool, integers, floats and objects)"
                    ))
                })?;
                Ok(Obj::Dtype(dtype))
            }
            Callable::Scalar => {
                let (Some(&dtype), Some(&data)) = (args.first(), args.get(1)) else {
                    return Err(self.invalid("numpy scalar expects (dtype, bytes)"));
                };
                let Obj::Dtype(dtype) = self.heap[dtype] else {
                    return Err(self.invalid("numpy scalar: first argument is not a dtype"));
                };
                let Obj::Bytes(bytes) = &self.heap[data] else {
                    return Err(self.invalid("numpy scalar: second argument is not bytes"));
                };
                if dtype.kind == ElementKind::Object || bytes.len() != dtype.size {
                    return Err(self.invalid(format!(
                        "numpy scalar of {} bytes for a dtype of {} bytes",
                        bytes.len(),
                        dtype.size
                    )));
                }
                let value = dtype.decode(bytes);
                Ok(match dtype.kind {
                    ElementKind::Bool => Obj::Bool(value != 0.0),
                    ElementKind::Int | ElementKind::Uint if value.abs() < 9.0e15 => {
                        Obj::Int(value as i64)
                    }
                    _ => Obj::Float(value),
                })
            }
            Callable::CodecsEncode => {
                let text = args.first().and_then(|&id| self.str_of(id));
                let encoding = args.get(1).and_then(|&id| self.str_of(id));
                match (text, encoding) {
                    (Some(text), Some("latin1" | "latin-1" | "iso-8859-1")) => {
                        let bytes: Option<Vec<u8>> = text
                            .chars()
                            .map(|c| u8::try_from(u32::from(c)).ok())
                            .collect();
                        bytes
                            .map(Obj::Bytes)
                            .ok_or_else(|| self.invalid("_codecs.encode: a character above U+00FF"))
                    }
                    _ => Err(self.invalid("_codecs.encode is read only as encode(str, 'latin1')")),
                }
            }
            Callable::OrderedDict => {
                if !args.is_empty() {
                    return Err(self.invalid("OrderedDict is read only when built empty"));
                }
                Ok(Obj::Dict(Vec::new()))
            }
            Callable::NdarrayType => Err(self.invalid("numpy.ndarray is not called directly")),
        }
    }

    fn int_of(&self, id: usize) -> Option<i64> {
        match self.heap[id] {
            Obj::Int(i) => Some(i),
            Obj::Bool(b) => Some(i64::from(b)),
            _ => None,
        }
    }

    fn build(&mut self, target: usize, state: usize) -> Result<(), PickleError> {
        match self.heap[target].clone() {
            Obj::Dtype(mut dtype) => {
                let items = self.tuple_items(state)?;
                let order = items
                    .get(1)
                    .and_then(|&id| self.str_of(id))
                    .ok_or_else(|| self.invalid("dtype state without a byte order"))?;
                dtype.big_endian = match order {
                    ">" => true,
                    "<" | "|" | "=" => false,
                    other => return Err(self.invalid(format!("dtype byte order `{other}`"))),
                };
                self.heap[target] = Obj::Dtype(dtype);
                Ok(())
            }
            Obj::PendingArray => {
                let mut items = self.tuple_items(state)?;
                // (version, shape, dtype, is_fortran, data), or without the version.
                if items.len() == 5 {
                    items.remove(0);
                }
                if items.len() != 4 {
                    return Err(self.invalid("array state is not (shape, dtype, is_fortran, data)"));
                }
                let shape_items = self.tuple_items(items[0])?;
                let mut shape = Vec::with_capacity(shape_items.len());
                for id in shape_items {
                    let d = self
                        .int_of(id)
                        .and_then(|d| usize::try_from(d).ok())
                        .ok_or_else(|| {
                            self.invalid("array shape holds a negative or non-integer size")
                        })?;
                    shape.push(d);
                }
                let Obj::Dtype(dtype) = self.heap[items[1]] else {
                    return Err(self.invalid("array state: no dtype"));
                };
                let fortran = self
                    .int_of(items[2])
                    .ok_or_else(|| self.invalid("array state: is_fortran is not a bool"))?;
                if fortran != 0 && shape.iter().filter(|&&d| d > 1).count() > 1 {
                    return Err(self.invalid("Fortran-ordered arrays are not read"));
                }
                let count = shape
                    .iter()
                    .try_fold(1usize, |acc, &d| acc.checked_mul(d))
                    .ok_or_else(|| self.invalid("array shape overflows"))?;
                let (raw, objects) = match (&self.heap[items[3]], dtype.kind) {
                    (Obj::List(objects), ElementKind::Object) => {
                        if objects.len() != count {
                            return Err(self.invalid(format!(
                                "object array of shape {shape:?} holds {} objects",
                                objects.len()
                            )));
                        }
                        (None, objects.clone())
                    }
                    (Obj::Bytes(raw), kind) if kind != ElementKind::Object => {
                        if Some(raw.len()) != count.checked_mul(dtype.size) {
                            return Err(self.invalid(format!(
                                "array of shape {shape:?} and {}-byte elements holds {} bytes",
                                dtype.size,
                                raw.len()
                            )));
                        }
                        (Some(raw.clone()), Vec::new())
                    }
                    _ => return Err(self.invalid("array data does not match its dtype")),
                };
                self.heap[target] = Obj::Array {
                    shape,
                    dtype,
                    raw,
                    objects,
                };
                Ok(())
            }
            _ => Err(self.invalid("BUILD is only read for numpy arrays and dtypes")),
        }
    }

    fn run(&mut self) -> Result<usize, PickleError> {
        loop {
            let offset = self.pos;
            let opcode = self.u8()?;
            match opcode {
                op::PROTO => {
                    let version = self.u8()?;
                    if version > 5 {
                        return Err(self.invalid(format!("pickle protocol {version}")));
                    }
                }
                op::FRAME => {
                    self.take(8)?;
                }
                op::STOP => {
                    let id = self.pop()?;
                    if self.pos != self.bytes.len() {
                        return Err(PickleError::Trailing {
                            offset,
                            extra: self.bytes.len() - self.pos,
                        });
                    }
                    return Ok(id);
                }
                op::MARK => self.stack.push(Slot::Mark),
                op::POP => {
                    self.stack
                        .pop()
                        .ok_or_else(|| self.invalid("stack underflow"))?;
                }
                op::POP_MARK => {
                    self.pop_mark()?;
                }
                op::DUP => {
                    let id = self.top()?;
                    self.stack.push(Slot::Obj(id));
                }
                op::NONE => self.push(Obj::None),
                op::NEWTRUE => self.push(Obj::Bool(true)),
                op::NEWFALSE => self.push(Obj::Bool(false)),
                op::BININT => {
                    let v = self.u32()? as i32;
                    self.push(Obj::Int(i64::from(v)));
                }
                op::BININT1 => {
                    let v = self.u8()?;
                    self.push(Obj::Int(i64::from(v)));
                }
                op::BININT2 => {
                    let v = self.u16()?;
                    self.push(Obj::Int(i64::from(v)));
                }
                op::LONG1 | op::LONG4 => {
                    let n = if opcode == op::LONG1 {
                        usize::from(self.u8()?)
                    } else {
                        self.u32()? as usize
                    };
                    if n > 8 {
                        return Err(
                            self.invalid(format!("integer of {n} bytes (at most 8 are read)"))
                        );
                    }
                    let b = self.take(n)?;
                    let mut buf = [0u8; 8];
                    buf[..n].copy_from_slice(b);
                    let value = if n == 0 {
                        0
                    } else {
                        let shift = 64 - 8 * n as u32;
                        (i64::from_le_bytes(buf) << shift) >> shift
                    };
                    self.push(Obj::Int(value));
                }
                op::BINFLOAT => {
                    let b = self.take(8)?;
                    self.push(Obj::Float(f64::from_be_bytes(
                        b.try_into().expect("8 bytes"),
                    )));
                }
                op::SHORT_BINUNICODE | op::BINUNICODE | op::BINUNICODE8 => {
                    let n = match opcode {
                        op::SHORT_BINUNICODE => usize::from(self.u8()?),
                        op::BINUNICODE => self.u32()? as usize,
                        _ => self.u64_len()?,
                    };
                    let b = self.take(n)?;
                    let s =
                        std::str::from_utf8(b).map_err(|_| self.invalid("string is not UTF-8"))?;
                    self.push(Obj::Str(s.to_string()));
                }
                op::SHORT_BINBYTES | op::BINBYTES | op::BINBYTES8 | op::BYTEARRAY8 => {
                    let n = match opcode {
                        op::SHORT_BINBYTES => usize::from(self.u8()?),
                        op::BINBYTES => self.u32()? as usize,
                        _ => self.u64_len()?,
                    };
                    let b = self.take(n)?.to_vec();
                    self.push(Obj::Bytes(b));
                }
                op::EMPTY_LIST => self.push(Obj::List(Vec::new())),
                op::EMPTY_DICT => self.push(Obj::Dict(Vec::new())),
                op::EMPTY_TUPLE => self.push(Obj::Tuple(Vec::new())),
                op::TUPLE => {
                    let items = self.pop_mark()?;
                    self.push(Obj::Tuple(items));
                }
                op::TUPLE1 | op::TUPLE2 | op::TUPLE3 => {
                    let n = usize::from(opcode - op::TUPLE1 + 1);
                    let mut items = Vec::with_capacity(n);
                    for _ in 0..n {
                        items.push(self.pop()?);
                    }
                    items.reverse();
                    self.push(Obj::Tuple(items));
                }
                op::APPEND | op::APPENDS => {
                    let items = if opcode == op::APPEND {
                        vec![self.pop()?]
                    } else {
                        self.pop_mark()?
                    };
                    let list = self.top()?;
                    match &mut self.heap[list] {
                        Obj::List(existing) => existing.extend(items),
                        _ => return Err(self.invalid("APPEND to an object that is not a list")),
                    }
                }
                op::SETITEM | op::SETITEMS => {
                    let items = if opcode == op::SETITEM {
                        let value = self.pop()?;
                        let key = self.pop()?;
                        vec![key, value]
                    } else {
                        self.pop_mark()?
                    };
                    if items.len() % 2 != 0 {
                        return Err(self.invalid("SETITEMS with an odd number of items"));
                    }
                    let dict = self.top()?;
                    match &mut self.heap[dict] {
                        Obj::Dict(pairs) => {
                            pairs.extend(items.chunks_exact(2).map(|kv| (kv[0], kv[1])))
                        }
                        _ => return Err(self.invalid("SETITEM on an object that is not a dict")),
                    }
                }
                op::GLOBAL => {
                    let module = self.line()?.to_string();
                    let name = self.line()?.to_string();
                    self.global(&module, &name)?;
                }
                op::STACK_GLOBAL => {
                    let name = self.pop()?;
                    let module = self.pop()?;
                    let (Some(module), Some(name)) = (self.str_of(module), self.str_of(name))
                    else {
                        return Err(self.invalid("STACK_GLOBAL needs two strings"));
                    };
                    let (module, name) = (module.to_string(), name.to_string());
                    self.global(&module, &name)?;
                }
                op::REDUCE | op::NEWOBJ => {
                    let args = self.pop()?;
                    let callable = self.pop()?;
                    let obj = self.reduce(callable, args)?;
                    self.push(obj);
                }
                op::BUILD => {
                    let state = self.pop()?;
                    let target = self.top()?;
                    self.build(target, state)?;
                }
                op::MEMOIZE => {
                    let id = self.top()?;
                    let index = self.memo.len() as u32;
                    self.memo.insert(index, id);
                }
                op::BINPUT | op::LONG_BINPUT => {
                    let index = if opcode == op::BINPUT {
                        u32::from(self.u8()?)
                    } else {
                        self.u32()?
                    };
                    let id = self.top()?;
                    self.memo.insert(index, id);
                }
                op::BINGET | op::LONG_BINGET => {
                    let index = if opcode == op::BINGET {
                        u32::from(self.u8()?)
                    } else {
                        self.u32()?
                    };
                    let id = *self.memo.get(&index).ok_or_else(|| {
                        self.invalid(format!("memo entry {index} was never stored"))
                    })?;
                    self.stack.push(Slot::Obj(id));
                }
                op::EMPTY_SET => {
                    return Err(self.invalid("sets are not read"));
                }
                _ => return Err(PickleError::Opcode { opcode, offset }),
            }
        }
    }
}

struct Converter<'m> {
    heap: &'m [Obj],
    budget: usize,
    /// Converted arrays by heap id: an array shared through the memo is built once.
    arrays: HashMap<usize, Rc<Array>>,
}

impl Converter<'_> {
    fn convert(&mut self, id: usize, depth: usize) -> Result<Value, PickleError> {
        if depth > MAX_DEPTH {
            return Err(PickleError::TooLarge {
                detail: format!("nesting deeper than {MAX_DEPTH}"),
            });
        }
        self.budget = self
            .budget
            .checked_sub(1)
            .ok_or_else(|| PickleError::TooLarge {
                detail: "more values than the input can describe (memo references repeat too much)"
                    .into(),
            })?;
        let heap = self.heap;
        Ok(match &heap[id] {
            Obj::None => Value::None,
            Obj::Bool(b) => Value::Bool(*b),
            Obj::Int(i) => Value::Int(*i),
            Obj::Float(f) => Value::Float(*f),
            Obj::Str(s) => Value::Str(s.clone()),
            Obj::Bytes(b) => Value::Bytes(b.clone()),
            Obj::List(items) => Value::List(self.convert_all(items, depth)?),
            Obj::Tuple(items) => Value::Tuple(self.convert_all(items, depth)?),
            Obj::Dict(pairs) => {
                let mut out = Vec::with_capacity(pairs.len());
                for &(k, v) in pairs {
                    out.push((self.convert(k, depth + 1)?, self.convert(v, depth + 1)?));
                }
                Value::Dict(out)
            }
            Obj::Array {
                shape,
                dtype,
                raw,
                objects,
            } => {
                if let Some(array) = self.arrays.get(&id) {
                    return Ok(Value::Array(Rc::clone(array)));
                }
                let data = match raw {
                    Some(raw) => ArrayData::Numeric(
                        raw.chunks_exact(dtype.size)
                            .map(|c| dtype.decode(c))
                            .collect(),
                    ),
                    None => ArrayData::Object(self.convert_all(objects, depth)?),
                };
                let array = Rc::new(Array {
                    shape: shape.clone(),
                    dtype: *dtype,
                    data,
                });
                self.arrays.insert(id, Rc::clone(&array));
                Value::Array(array)
            }
            Obj::Dtype(_) | Obj::Callable(_) | Obj::PendingArray => {
                return Err(PickleError::Invalid {
                    offset: 0,
                    detail: "a numpy dtype, an unbuilt array or a callable stands where a value was expected"
                        .into(),
                });
            }
        })
    }

    fn convert_all(&mut self, ids: &[usize], depth: usize) -> Result<Vec<Value>, PickleError> {
        let mut out = Vec::with_capacity(ids.len().min(self.budget));
        for &id in ids {
            out.push(self.convert(id, depth + 1)?);
        }
        Ok(out)
    }
}

/// Reads one pickle (the whole of `bytes`, nothing after its `STOP`) without executing it.
pub fn unpickle(bytes: &[u8]) -> Result<Value, PickleError> {
    let mut machine = Machine {
        bytes,
        pos: 0,
        heap: Vec::new(),
        stack: Vec::new(),
        memo: HashMap::new(),
    };
    let root = machine.run()?;
    let mut converter = Converter {
        heap: &machine.heap,
        budget: bytes
            .len()
            .saturating_mul(MAX_NODES_PER_BYTE)
            .saturating_add(NODE_ALLOWANCE),
        arrays: HashMap::new(),
    };
    converter.convert(root, 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `pickle.dumps({"a": [1, 2.5, True, None], "b": (b"xy", "s")}, protocol=4)` by CPython.
    const PLAIN: &[u8] = b"\x80\x04\x95)\x00\x00\x00\x00\x00\x00\x00}\x94(\x8c\x01a\x94]\x94(K\x01G@\x04\x00\x00\x00\x00\x00\x00\x88Ne\x8c\x01b\x94C\x02xy\x94\x8c\x01s\x94\x86\x94u.";

    #[test]
    fn plain_values_read() {
        let value = unpickle(PLAIN).unwrap();
        assert_eq!(
            value.get("a"),
            Some(&Value::List(vec![
                Value::Int(1),
                Value::Float(2.5),
                Value::Bool(true),
                Value::None
            ]))
        );
        assert_eq!(
            value.get("b"),
            Some(&Value::Tuple(vec![
                Value::Bytes(b"xy".to_vec()),
                Value::Str("s".into())
            ]))
        );
    }

    #[test]
    fn os_system_is_refused_by_name_before_anything_runs() {
        // pickle.dumps of an object whose __reduce__ returns (os.system, ("echo hi",)), protocol 2.
        let evil = b"\x80\x02cposix\nsystem\nq\x00X\x07\x00\x00\x00echo hiq\x01\x85q\x02Rq\x03.";
        let err = unpickle(evil).unwrap_err();
        assert_eq!(
            err,
            PickleError::Global {
                module: "posix".into(),
                name: "system".into()
            }
        );
        assert!(err.to_string().contains("posix.system"), "{err}");
        // The same through STACK_GLOBAL (protocol 4).
        let evil4 = b"\x80\x04\x8c\x08builtins\x8c\x04eval\x93\x8c\x041+1\x85R.";
        assert!(matches!(unpickle(evil4), Err(PickleError::Global { name, .. }) if name == "eval"));
    }

    #[test]
    fn trailing_bytes_and_truncation_are_refused() {
        let mut longer = PLAIN.to_vec();
        longer.push(b'N');
        assert!(matches!(
            unpickle(&longer),
            Err(PickleError::Trailing { extra: 1, .. })
        ));
        for cut in 0..PLAIN.len() {
            assert!(unpickle(&PLAIN[..cut]).is_err(), "cut at {cut}");
        }
    }

    #[test]
    fn a_huge_length_field_allocates_nothing() {
        // BINBYTES8 claiming 2^60 bytes.
        let bytes = b"\x80\x04\x8e\x00\x00\x00\x00\x00\x00\x00\x10.";
        assert!(matches!(
            unpickle(bytes),
            Err(PickleError::Truncated { .. })
        ));
    }

    #[test]
    fn memo_references_cannot_blow_up_the_tree() {
        // l0 = [None]; l1 = [l0, l0]; l2 = [l1, l1]; ... 40 doublings: 2^40 nodes.
        let mut bytes = b"\x80\x04]\x94N\x61".to_vec();
        for level in 0..40u32 {
            bytes.extend_from_slice(b"]\x94");
            let get = |i: u32| [b'j', (i & 0xff) as u8, (i >> 8) as u8, 0, 0];
            bytes.extend_from_slice(&get(2 * level));
            bytes.push(b'a');
            bytes.extend_from_slice(&get(2 * level));
            bytes.push(b'a');
            // Memoize the list again under the next even index.
            bytes.push(0x94);
        }
        bytes.push(b'.');
        // Indices: each level stores 2 entries (MEMOIZE after EMPTY_LIST, then after the
        // appends); the reference above uses the second of the previous level.
        let err = unpickle(&bytes).unwrap_err();
        assert!(matches!(err, PickleError::TooLarge { .. }), "{err}");
    }

    #[test]
    fn deep_nesting_is_refused() {
        let mut bytes = b"\x80\x04".to_vec();
        bytes.extend(std::iter::repeat_n(b']', 100));
        bytes.push(b'N');
        bytes.extend(std::iter::repeat_n(b'a', 100));
        bytes.push(b'.');
        assert!(matches!(
            unpickle(&bytes),
            Err(PickleError::TooLarge { .. })
        ));
    }

    #[test]
    fn half_floats_decode() {
        assert_eq!(half_to_f64(0x3c00), 1.0);
        assert_eq!(half_to_f64(0xc000), -2.0);
        assert_eq!(half_to_f64(0x3555), 0.333251953125);
        assert!(half_to_f64(0x7c00).is_infinite());
    }
}
