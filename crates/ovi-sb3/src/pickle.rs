//! A minimal, non-executing pickle virtual machine.
//!
//! It covers what `torch.save(state_dict)` emits (protocol 2: `GLOBAL`, `BINPERSID`,
//! `REDUCE` of `collections.OrderedDict` and `torch._utils._rebuild_tensor_v2`, ...) and
//! what cloudpickle writes for SB3's `:serialized:` class references (protocol 4/5:
//! `FRAME`, `SHORT_BINUNICODE`, `STACK_GLOBAL`, `MEMOIZE`). Nothing is ever imported or
//! called: globals stay symbolic, and `REDUCE` of an unknown callable yields an opaque
//! [`Value::Object`], so a hostile pickle can at worst produce an error.
//!
//! Every length read from the stream is checked against the bytes that remain before
//! anything is allocated, so truncated or bit-flipped input fails cleanly; nesting depth
//! and the total size of memo copies are bounded, so hostile input cannot exhaust the
//! stack or memory.
//!
//! Limitation: the memo holds copies, not shared references, so a container mutated
//! after it was memoised is not seen through later `BINGET`s. `torch.save` never relies
//! on that for the state dict itself (it memoises the `OrderedDict` class, strings,
//! storages and finished tuples).

use crate::error::{Result, Sb3Error};

/// A value on the pickle stack.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Bytes(Vec<u8>),
    Tuple(Vec<Value>),
    List(Vec<Value>),
    /// Insertion-ordered (pickle dicts and OrderedDicts keep the order they were built in).
    Dict(Vec<(Value, Value)>),
    /// A `module.name` reference (from `GLOBAL` / `STACK_GLOBAL`), never resolved.
    Global {
        module: String,
        name: String,
    },
    /// A `torch.*Storage` persistent reference: `('storage', type, key, location, numel)`.
    Storage {
        dtype: String,
        key: String,
        numel: u64,
    },
    /// The result of `torch._utils._rebuild_tensor_v2(storage, offset, size, stride, ...)`.
    Tensor(TensorRef),
    /// The result of calling anything else; kept symbolic.
    Object {
        callable: Box<Value>,
        args: Box<Value>,
    },
}

/// A tensor as the pickle describes it; its bytes live in `archive/data/<key>`.
#[derive(Debug, Clone, PartialEq)]
pub struct TensorRef {
    /// Storage class name, e.g. `FloatStorage`.
    pub dtype: String,
    pub key: String,
    pub storage_numel: u64,
    /// Offset into the storage, in elements.
    pub offset: u64,
    pub size: Vec<u64>,
    pub stride: Vec<u64>,
}

/// Upper bound on stack length and mark count: state dicts have a few hundred
/// objects, so a much larger count means a malformed or hostile stream.
const LIMIT: usize = 1 << 20;
/// Maximum nesting of containers. Real state dicts nest 4 deep; a bound keeps the
/// recursive `Drop`/`Clone` of [`Value`] from overflowing the stack on hostile input.
const MAX_DEPTH: u32 = 64;
/// Total nodes `BINGET`/`DUP` may copy. Copies are by value (no sharing), so without a
/// budget a few kilobytes of memo re-use could build an exponentially large tree.
const CLONE_BUDGET: usize = 1 << 20;
/// Largest dict. Keys are compared linearly (values are not hashable), so this bounds the
/// quadratic cost of SETITEMS; a state dict has a few entries per layer.
const MAX_DICT: usize = 1 << 14;

/// A stack or memo slot: the value and its nesting depth (1 for a scalar).
type Slot = (Value, u32);

struct Vm<'a> {
    data: &'a [u8],
    pos: usize,
    entry: &'a str,
    stack: Vec<Slot>,
    marks: Vec<usize>,
    memo: std::collections::HashMap<usize, Slot>,
    clone_budget: usize,
}

/// Number of nodes in `v` (its depth is bounded by `MAX_DEPTH`, so recursion is safe).
fn nodes(v: &Value) -> usize {
    match v {
        Value::Tuple(xs) | Value::List(xs) => 1 + xs.iter().map(nodes).sum::<usize>(),
        Value::Dict(kv) => 1 + kv.iter().map(|(k, v)| nodes(k) + nodes(v)).sum::<usize>(),
        Value::Object { callable, args } => 1 + nodes(callable) + nodes(args),
        _ => 1,
    }
}

/// Runs the pickle in `data` and returns the value `STOP` leaves on the stack.
/// `entry` names the stream in errors.
pub fn load(data: &[u8], entry: &str) -> Result<Value> {
    let mut vm = Vm {
        data,
        pos: 0,
        entry,
        stack: Vec::new(),
        marks: Vec::new(),
        memo: std::collections::HashMap::new(),
        clone_budget: CLONE_BUDGET,
    };
    vm.run()
}

impl<'a> Vm<'a> {
    fn err<T>(&self, msg: impl Into<String>) -> Result<T> {
        Err(Sb3Error::Pickle {
            entry: self.entry.to_string(),
            offset: self.pos,
            msg: msg.into(),
        })
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        match self.pos.checked_add(n) {
            Some(end) if end <= self.data.len() => {
                let s = &self.data[self.pos..end];
                self.pos = end;
                Ok(s)
            }
            _ => self.err(format!(
                "truncated: need {n} bytes, {} left",
                self.data.len() - self.pos
            )),
        }
    }

    fn u8(&mut self) -> Result<u8> {
        Ok(self.take(1)?[0])
    }
    fn u16(&mut self) -> Result<u16> {
        let b = self.take(2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }
    fn u32(&mut self) -> Result<u32> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn u64(&mut self) -> Result<u64> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }

    /// Reads a newline-terminated line (for text-mode `GLOBAL`).
    fn line(&mut self) -> Result<String> {
        let rest = &self.data[self.pos..];
        match rest.iter().position(|&b| b == b'\n') {
            Some(i) => {
                let s = String::from_utf8_lossy(&rest[..i]).into_owned();
                self.pos += i + 1;
                Ok(s)
            }
            None => self.err("truncated: unterminated line"),
        }
    }

    fn utf8(&mut self, n: u64) -> Result<String> {
        let n = usize::try_from(n).or_else(|_| self.err("string length overflows"))?;
        let b = self.take(n)?;
        match std::str::from_utf8(b) {
            Ok(s) => Ok(s.to_string()),
            Err(_) => self.err("invalid UTF-8 in string"),
        }
    }

    /// Pushes a scalar (depth 1).
    fn push(&mut self, v: Value) -> Result<()> {
        self.push_slot((v, 1))
    }

    fn push_slot(&mut self, s: Slot) -> Result<()> {
        if self.stack.len() >= LIMIT {
            return self.err("stack too deep");
        }
        if s.1 > MAX_DEPTH {
            return self.err(format!("containers nested deeper than {MAX_DEPTH}"));
        }
        self.stack.push(s);
        Ok(())
    }

    /// Pushes a container built from children of the given slots' depths.
    fn push_built(&mut self, v: Value, child_depth: u32) -> Result<()> {
        self.push_slot((v, child_depth + 1))
    }

    fn pop_slot(&mut self) -> Result<Slot> {
        // A pop must not reach below the innermost mark (as CPython's fence).
        let floor = self.marks.last().copied().unwrap_or(0);
        if self.stack.len() <= floor {
            return self.err("stack underflow");
        }
        match self.stack.pop() {
            Some(v) => Ok(v),
            None => self.err("stack underflow"),
        }
    }

    fn pop(&mut self) -> Result<Value> {
        Ok(self.pop_slot()?.0)
    }

    fn top_mut(&mut self) -> Result<&mut Slot> {
        let floor = self.marks.last().copied().unwrap_or(0);
        if self.stack.len() <= floor {
            return self.err("stack underflow");
        }
        let n = self.stack.len();
        Ok(&mut self.stack[n - 1])
    }

    /// Pops everything above the innermost mark, and the mark; also returns the
    /// deepest popped depth.
    fn pop_mark(&mut self) -> Result<(Vec<Value>, u32)> {
        match self.marks.pop() {
            Some(m) if m <= self.stack.len() => {
                let slots = self.stack.split_off(m);
                let d = slots.iter().map(|s| s.1).max().unwrap_or(0);
                Ok((slots.into_iter().map(|s| s.0).collect(), d))
            }
            _ => self.err("no MARK on the stack"),
        }
    }

    /// Copies a slot, charging the clone budget.
    fn copy(&mut self, s: &Slot) -> Result<Slot> {
        let n = nodes(&s.0);
        if n > self.clone_budget {
            return self.err("memo/DUP copies exceed the size budget");
        }
        self.clone_budget -= n;
        Ok(s.clone())
    }

    fn memo_put(&mut self, idx: usize) -> Result<()> {
        if self.memo.len() >= LIMIT {
            return self.err("too many memo entries");
        }
        let s = match self.stack.last() {
            Some(s) => s.clone(),
            None => return self.err("memoize on empty stack"),
        };
        let s = self.copy(&s)?;
        self.memo.insert(idx, s);
        Ok(())
    }

    fn memo_get(&mut self, idx: usize) -> Result<()> {
        match self.memo.get(&idx).cloned() {
            Some(s) => {
                let s = self.copy(&s)?;
                self.push_slot(s)
            }
            None => self.err(format!("memo index {idx} not set")),
        }
    }

    fn run(&mut self) -> Result<Value> {
        loop {
            let op = self.u8()?;
            match op {
                0x80 => {
                    // PROTO
                    let p = self.u8()?;
                    if p > 5 {
                        return self.err(format!("unsupported pickle protocol {p}"));
                    }
                }
                0x95 => {
                    // FRAME: a length hint only.
                    self.u64()?;
                }
                b'.' => {
                    // STOP
                    return self.pop();
                }
                b'(' => {
                    if self.marks.len() >= LIMIT {
                        return self.err("too many marks");
                    }
                    self.marks.push(self.stack.len());
                }
                b'N' => self.push(Value::None)?,
                0x88 => self.push(Value::Bool(true))?,
                0x89 => self.push(Value::Bool(false))?,
                b'J' => {
                    let v = self.u32()? as i32;
                    self.push(Value::Int(v as i64))?
                }
                b'K' => {
                    let v = self.u8()?;
                    self.push(Value::Int(v as i64))?
                }
                b'M' => {
                    let v = self.u16()?;
                    self.push(Value::Int(v as i64))?
                }
                0x8a => {
                    // LONG1: little-endian two's complement of n bytes.
                    let n = self.u8()? as usize;
                    let b = self.take(n)?;
                    if n > 8 {
                        return self.err("LONG1 wider than 64 bits");
                    }
                    let mut v: i64 = 0;
                    for (i, &x) in b.iter().enumerate() {
                        v |= (x as i64) << (8 * i);
                    }
                    if n > 0 && n < 8 && b[n - 1] & 0x80 != 0 {
                        v -= 1i64 << (8 * n);
                    }
                    self.push(Value::Int(v))?
                }
                b'G' => {
                    let b = self.take(8)?;
                    let mut a = [0u8; 8];
                    a.copy_from_slice(b);
                    self.push(Value::Float(f64::from_be_bytes(a)))?
                }
                b'X' => {
                    let n = self.u32()? as u64;
                    let s = self.utf8(n)?;
                    self.push(Value::Str(s))?
                }
                0x8c => {
                    let n = self.u8()? as u64;
                    let s = self.utf8(n)?;
                    self.push(Value::Str(s))?
                }
                0x8d => {
                    let n = self.u64()?;
                    let s = self.utf8(n)?;
                    self.push(Value::Str(s))?
                }
                b'U' | b'T' | b'C' | b'B' => {
                    // SHORT_BINSTRING, BINSTRING, SHORT_BINBYTES, BINBYTES
                    let n = if op == b'U' || op == b'C' {
                        self.u8()? as usize
                    } else {
                        self.u32()? as usize
                    };
                    let b = self.take(n)?.to_vec();
                    let v = if op == b'U' || op == b'T' {
                        Value::Str(String::from_utf8_lossy(&b).into_owned())
                    } else {
                        Value::Bytes(b)
                    };
                    self.push(v)?
                }
                b')' => self.push(Value::Tuple(Vec::new()))?,
                b'}' => self.push(Value::Dict(Vec::new()))?,
                b']' => self.push(Value::List(Vec::new()))?,
                b't' => {
                    let (items, d) = self.pop_mark()?;
                    self.push_built(Value::Tuple(items), d)?
                }
                b'l' => {
                    let (items, d) = self.pop_mark()?;
                    self.push_built(Value::List(items), d)?
                }
                b'd' => {
                    let (items, d) = self.pop_mark()?;
                    if items.len() / 2 > MAX_DICT {
                        return self.err(format!("dict with more than {MAX_DICT} entries"));
                    }
                    let kv = self.pairs(items)?;
                    self.push_built(Value::Dict(kv), d)?
                }
                0x85..=0x87 => {
                    let n = (op - 0x84) as usize;
                    let mut items = Vec::with_capacity(n);
                    let mut d = 0;
                    for _ in 0..n {
                        let s = self.pop_slot()?;
                        d = d.max(s.1);
                        items.push(s.0);
                    }
                    items.reverse();
                    self.push_built(Value::Tuple(items), d)?
                }
                b'q' => {
                    let i = self.u8()? as usize;
                    self.memo_put(i)?
                }
                b'r' => {
                    let i = self.u32()? as usize;
                    self.memo_put(i)?
                }
                0x94 => {
                    // MEMOIZE
                    let i = self.memo.len();
                    self.memo_put(i)?
                }
                b'h' => {
                    let i = self.u8()? as usize;
                    self.memo_get(i)?
                }
                b'j' => {
                    let i = self.u32()? as usize;
                    self.memo_get(i)?
                }
                b'c' => {
                    let module = self.line()?;
                    let name = self.line()?;
                    self.push(Value::Global { module, name })?
                }
                0x93 => {
                    // STACK_GLOBAL
                    let name = self.pop()?;
                    let module = self.pop()?;
                    match (module, name) {
                        (Value::Str(module), Value::Str(name)) => {
                            self.push(Value::Global { module, name })?
                        }
                        _ => return self.err("STACK_GLOBAL needs two strings"),
                    }
                }
                b'Q' => {
                    let pid = self.pop()?;
                    let v = self.persistent(pid)?;
                    self.push(v)?
                }
                b'R' | 0x81 => {
                    // REDUCE, or NEWOBJ (cls.__new__(cls, *args)): both kept symbolic
                    // unless they are one of the few torch/collections calls we know.
                    let (args, da) = self.pop_slot()?;
                    let (callable, dc) = self.pop_slot()?;
                    let v = self.reduce(callable, args)?;
                    let d = if matches!(v, Value::Object { .. }) {
                        da.max(dc)
                    } else {
                        0
                    };
                    self.push_built(v, d)?
                }
                b'b' => {
                    // BUILD: setstate on an object; state dicts get `_metadata` this way,
                    // which we do not need, so the state is dropped.
                    self.pop()?;
                    self.top_mut()?;
                }
                b's' => {
                    let (v, dv) = self.pop_slot()?;
                    let (k, dk) = self.pop_slot()?;
                    self.dict_insert(vec![(k, v)], dv.max(dk))?
                }
                b'u' => {
                    let (items, d) = self.pop_mark()?;
                    let pairs = self.pairs(items)?;
                    self.dict_insert(pairs, d)?
                }
                b'a' => {
                    let (v, d) = self.pop_slot()?;
                    self.list_extend(vec![v], d)?
                }
                b'e' => {
                    let (items, d) = self.pop_mark()?;
                    self.list_extend(items, d)?
                }
                b'0' => {
                    self.pop()?;
                }
                b'2' => {
                    let s = self.top_mut()?.clone();
                    let s = self.copy(&s)?;
                    self.push_slot(s)?
                }
                _ => return self.err(format!("unsupported opcode 0x{op:02x}")),
            }
        }
    }

    fn pairs(&self, items: Vec<Value>) -> Result<Vec<(Value, Value)>> {
        if !items.len().is_multiple_of(2) {
            return self.err("odd number of items for a dict");
        }
        let mut out = Vec::with_capacity(items.len() / 2);
        let mut it = items.into_iter();
        while let (Some(k), Some(v)) = (it.next(), it.next()) {
            out.push((k, v));
        }
        Ok(out)
    }

    /// Grows the container on top of the stack by children of depth `child_depth`.
    fn deepen(&mut self, child_depth: u32) -> Result<()> {
        let top = self.top_mut()?;
        top.1 = top.1.max(child_depth + 1);
        if top.1 > MAX_DEPTH {
            return self.err(format!("containers nested deeper than {MAX_DEPTH}"));
        }
        Ok(())
    }

    fn dict_insert(&mut self, pairs: Vec<(Value, Value)>, child_depth: u32) -> Result<()> {
        self.deepen(child_depth)?;
        match &mut self.top_mut()?.0 {
            Value::Dict(d) => {
                if d.len().saturating_add(pairs.len()) > MAX_DICT {
                    return Err(Sb3Error::Pickle {
                        entry: self.entry.to_string(),
                        offset: self.pos,
                        msg: format!("dict with more than {MAX_DICT} entries"),
                    });
                }
                for (k, v) in pairs {
                    // Later keys replace earlier ones, as in Python.
                    if let Some(slot) = d.iter_mut().find(|(ek, _)| *ek == k) {
                        slot.1 = v;
                    } else {
                        d.push((k, v));
                    }
                }
                Ok(())
            }
            // SETITEMS on something we keep symbolic: ignore, the value is not used.
            Value::Object { .. } => Ok(()),
            _ => self.err("SETITEM(S) on a non-dict"),
        }
    }

    fn list_extend(&mut self, items: Vec<Value>, child_depth: u32) -> Result<()> {
        self.deepen(child_depth)?;
        match &mut self.top_mut()?.0 {
            Value::List(l) => {
                l.extend(items);
                Ok(())
            }
            Value::Object { .. } => Ok(()),
            _ => self.err("APPEND(S) on a non-list"),
        }
    }

    fn persistent(&self, pid: Value) -> Result<Value> {
        // torch: ('storage', <torch.XStorage>, key, location, numel)
        let Value::Tuple(t) = pid else {
            return self.err("persistent id is not a tuple");
        };
        match t.as_slice() {
            [Value::Str(tag), Value::Global { name, .. }, Value::Str(key), _loc, Value::Int(n)]
                if tag == "storage" && *n >= 0 =>
            {
                Ok(Value::Storage {
                    dtype: name.clone(),
                    key: key.clone(),
                    numel: *n as u64,
                })
            }
            _ => self.err("persistent id is not a torch storage reference"),
        }
    }

    fn reduce(&self, callable: Value, args: Value) -> Result<Value> {
        if let Value::Global { module, name } = &callable {
            match (module.as_str(), name.as_str()) {
                ("collections", "OrderedDict") => return Ok(Value::Dict(Vec::new())),
                ("torch._utils", "_rebuild_tensor_v2") | ("torch._utils", "_rebuild_tensor") => {
                    return self.rebuild_tensor(args)
                }
                ("torch._utils", "_rebuild_parameter") => {
                    // (tensor, requires_grad, backward_hooks): the tensor is what we need.
                    if let Value::Tuple(mut t) = args {
                        if !t.is_empty() {
                            if let Value::Tensor(_) = t[0] {
                                return Ok(t.swap_remove(0));
                            }
                        }
                    }
                    return self.err("_rebuild_parameter without a tensor");
                }
                _ => {}
            }
        }
        Ok(Value::Object {
            callable: Box::new(callable),
            args: Box::new(args),
        })
    }

    fn rebuild_tensor(&self, args: Value) -> Result<Value> {
        let Value::Tuple(t) = args else {
            return self.err("_rebuild_tensor_v2 args are not a tuple");
        };
        let ints = |v: &Value| -> Option<Vec<u64>> {
            match v {
                Value::Tuple(xs) | Value::List(xs) => xs
                    .iter()
                    .map(|x| match x {
                        Value::Int(i) if *i >= 0 => Some(*i as u64),
                        _ => None,
                    })
                    .collect(),
                _ => None,
            }
        };
        match t.as_slice() {
            [Value::Storage { dtype, key, numel }, Value::Int(off), size, stride, ..] if *off >= 0 => {
                let (Some(size), Some(stride)) = (ints(size), ints(stride)) else {
                    return self.err("tensor size/stride are not tuples of non-negative ints");
                };
                if size.len() != stride.len() {
                    return self.err("tensor size and stride differ in length");
                }
                Ok(Value::Tensor(TensorRef {
                    dtype: dtype.clone(),
                    key: key.clone(),
                    storage_numel: *numel,
                    offset: *off as u64,
                    size,
                    stride,
                }))
            }
            _ => self.err("_rebuild_tensor_v2 args are not (storage, offset, size, stride, ...)"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_values() {
        // pickle.dumps({'a': (1, 300, -2, 1.5, True, None)}, protocol=2)
        let p: &[u8] = b"\x80\x02}q\x00X\x01\x00\x00\x00aq\x01(K\x01M,\x01J\xfe\xff\xff\xffG?\xf8\x00\x00\x00\x00\x00\x00\x88Ntq\x02s.";
        let v = load(p, "t").unwrap();
        assert_eq!(
            v,
            Value::Dict(vec![(
                Value::Str("a".into()),
                Value::Tuple(vec![
                    Value::Int(1),
                    Value::Int(300),
                    Value::Int(-2),
                    Value::Float(1.5),
                    Value::Bool(true),
                    Value::None
                ])
            )])
        );
    }

    #[test]
    fn stack_global_protocol5() {
        // base64-decoded SB3 1.7 `policy_class` `:serialized:` value.
        let p: &[u8] = b"\x80\x05\x95\x3b\x00\x00\x00\x00\x00\x00\x00\x8c\x21stable_baselines3.common.policies\x94\x8c\x11ActorCriticPolicy\x94\x93\x94.";
        assert_eq!(
            load(p, "t").unwrap(),
            Value::Global {
                module: "stable_baselines3.common.policies".into(),
                name: "ActorCriticPolicy".into()
            }
        );
    }

    #[test]
    fn hostile_nesting_and_blowup_are_errors() {
        let mut deep = b"\x80\x02".to_vec();
        deep.extend(std::iter::repeat_n(b']', 100));
        deep.extend(std::iter::repeat_n(b'a', 99));
        deep.push(b'.');
        assert!(matches!(load(&deep, "t"), Err(Sb3Error::Pickle { .. })));

        // x = []; 40 times: x = x_copy + [x_copy] — doubles the tree each time.
        let mut blow = b"\x80\x02]q\x00".to_vec();
        for _ in 0..40 {
            blow.extend_from_slice(b"h\x00h\x00aq\x00");
        }
        blow.push(b'.');
        let e = load(&blow, "t").unwrap_err().to_string();
        assert!(e.contains("budget"), "{e}");
    }

    #[test]
    fn malformed_inputs_are_errors() {
        for p in [
            &b""[..],
            b"\x80\x02",
            b"\x80\x02X\xff\xff\xff\xff",
            b"t.",
            b"0",
            b"\x80\x09.",
            b"h\x05.",
            b"(K\x01d.",
            b"\xff",
        ] {
            assert!(load(p, "t").is_err(), "{p:?}");
        }
    }
}
