"""Postcard's encoding, as wire types that also give serde_json's form of a value.

Postcard: u8 and bool are one byte, wider integers are LEB128 varints, floats are
little-endian, sequences, strings and byte slices carry a varint length, arrays and
struct fields have none, enums are a varint tag then the payload. The JSON form matches
what Rust's `serde_json` writes for the same value, so the golden description can be
read back on both sides.
"""

from __future__ import annotations

import dataclasses
import enum
import struct
import typing
from functools import cache
from typing import Any


class DecodeError(ValueError):
    """The bytes do not form a value of the expected type."""


class TruncatedError(DecodeError):
    """The bytes end before the value does."""


class Wire:
    """A wire type: postcard bytes and serde_json form of one kind of value."""

    def encode(self, value: Any, out: bytearray) -> None:  # noqa: D102
        raise NotImplementedError

    def decode(self, buf: bytes, pos: int) -> tuple[Any, int]:  # noqa: D102
        raise NotImplementedError

    def to_json(self, value: Any) -> Any:  # noqa: D102
        return value

    def from_json(self, obj: Any) -> Any:  # noqa: D102
        return obj


def take(buf: bytes, pos: int, n: int) -> bytes:
    """`n` bytes at `pos`, or a truncation error."""
    if pos + n > len(buf):
        raise TruncatedError(f"need {n} bytes at offset {pos}, have {len(buf) - pos}")
    return buf[pos : pos + n]


def read_varint(buf: bytes, pos: int, bits: int) -> tuple[int, int]:
    """An unsigned LEB128 varint of at most `bits` bits."""
    value, shift = 0, 0
    for i in range((bits + 6) // 7):
        byte = take(buf, pos + i, 1)[0]
        value |= (byte & 0x7F) << shift
        shift += 7
        if not byte & 0x80:
            if value >> bits:
                raise DecodeError(f"varint overflows u{bits}")
            return value, pos + i + 1
    raise DecodeError(f"varint longer than u{bits}")


def write_varint(value: int, out: bytearray) -> None:
    """Appends an unsigned LEB128 varint."""
    while True:
        byte = value & 0x7F
        value >>= 7
        out.append(byte | (0x80 if value else 0))
        if not value:
            return


class UInt(Wire):
    """An unsigned integer: u8 raw, wider ones as varints."""

    def __init__(self, bits: int) -> None:
        self.bits = bits

    def encode(self, value: int, out: bytearray) -> None:  # noqa: D102
        if not 0 <= value < 1 << self.bits:
            raise ValueError(f"{value} does not fit u{self.bits}")
        if self.bits == 8:
            out.append(value)
        else:
            write_varint(value, out)

    def decode(self, buf: bytes, pos: int) -> tuple[int, int]:  # noqa: D102
        if self.bits == 8:
            return take(buf, pos, 1)[0], pos + 1
        return read_varint(buf, pos, self.bits)


class Float(Wire):
    """A little-endian IEEE float; values are rounded to the wire precision on input."""

    def __init__(self, fmt: str) -> None:
        self.fmt = fmt
        self.size = struct.calcsize(fmt)

    def round(self, value: float) -> float:
        """The value as the wire carries it."""
        return struct.unpack(self.fmt, struct.pack(self.fmt, value))[0]

    def encode(self, value: float, out: bytearray) -> None:  # noqa: D102
        out += struct.pack(self.fmt, value)

    def decode(self, buf: bytes, pos: int) -> tuple[float, int]:  # noqa: D102
        return struct.unpack(self.fmt, take(buf, pos, self.size))[0], pos + self.size

    def to_json(self, value: float) -> float:
        """The shortest decimal that reads back to the same float, as serde writes it."""
        if self.size == 8 or value != value or value in (float("inf"), float("-inf")):
            return value
        for digits in range(1, 10):
            short = float(f"{value:.{digits}g}")
            if self.round(short) == value:
                return short
        return value

    def from_json(self, obj: Any) -> float:  # noqa: D102
        return self.round(float(obj))


class Bool(Wire):
    """One byte, 0 or 1."""

    def encode(self, value: bool, out: bytearray) -> None:  # noqa: D102
        out.append(1 if value else 0)

    def decode(self, buf: bytes, pos: int) -> tuple[bool, int]:  # noqa: D102
        byte = take(buf, pos, 1)[0]
        if byte > 1:
            raise DecodeError(f"bool byte {byte}")
        return bool(byte), pos + 1


class Str(Wire):
    """A UTF-8 string of at most `cap` bytes (heapless::String<cap>)."""

    def __init__(self, cap: int) -> None:
        self.cap = cap

    def encode(self, value: str, out: bytearray) -> None:  # noqa: D102
        data = value.encode()
        if len(data) > self.cap:
            raise ValueError(f"string of {len(data)} bytes exceeds {self.cap}")
        write_varint(len(data), out)
        out += data

    def decode(self, buf: bytes, pos: int) -> tuple[str, int]:  # noqa: D102
        n, pos = read_varint(buf, pos, 32)
        if n > self.cap:
            raise DecodeError(f"string of {n} bytes exceeds {self.cap}")
        try:
            return take(buf, pos, n).decode(), pos + n
        except UnicodeDecodeError as e:
            raise DecodeError(f"bad UTF-8: {e}") from e

    def from_json(self, obj: str) -> str:  # noqa: D102
        if len(obj.encode()) > self.cap:
            raise ValueError(f"string {obj!r} exceeds {self.cap} bytes")
        return obj


class Bytes(Wire):
    """A borrowed byte slice (`&[u8]`): length then raw bytes; JSON is a list of ints."""

    def encode(self, value: bytes, out: bytearray) -> None:  # noqa: D102
        write_varint(len(value), out)
        out += value

    def decode(self, buf: bytes, pos: int) -> tuple[bytes, int]:  # noqa: D102
        n, pos = read_varint(buf, pos, 32)
        return bytes(take(buf, pos, n)), pos + n

    def to_json(self, value: bytes) -> list[int]:  # noqa: D102
        return list(value)

    def from_json(self, obj: list[int]) -> bytes:  # noqa: D102
        return bytes(obj)


class Seq(Wire):
    """A sequence: fixed `length` (array, no prefix) or up to `cap` (heapless::Vec)."""

    def __init__(self, item: Wire, *, length: int | None = None, cap: int | None = None) -> None:
        self.item, self.length, self.cap = item, length, cap

    def encode(self, value: typing.Sequence[Any], out: bytearray) -> None:  # noqa: D102
        if self.length is not None and len(value) != self.length:
            raise ValueError(f"array of {len(value)} items, expected {self.length}")
        if self.length is None:
            if self.cap is not None and len(value) > self.cap:
                raise ValueError(f"{len(value)} items exceed capacity {self.cap}")
            write_varint(len(value), out)
        for v in value:
            self.item.encode(v, out)

    def decode(self, buf: bytes, pos: int) -> tuple[tuple[Any, ...], int]:  # noqa: D102
        n = self.length
        if n is None:
            n, pos = read_varint(buf, pos, 32)
            if self.cap is not None and n > self.cap:
                raise DecodeError(f"{n} items exceed capacity {self.cap}")
        items = []
        for _ in range(n):
            v, pos = self.item.decode(buf, pos)
            items.append(v)
        return tuple(items), pos

    def to_json(self, value: typing.Sequence[Any]) -> list[Any]:  # noqa: D102
        return [self.item.to_json(v) for v in value]

    def from_json(self, obj: list[Any]) -> tuple[Any, ...]:  # noqa: D102
        if self.length is not None and len(obj) != self.length:
            raise ValueError(f"array of {len(obj)} items, expected {self.length}")
        if self.cap is not None and len(obj) > self.cap:
            raise ValueError(f"{len(obj)} items exceed capacity {self.cap}")
        return tuple(self.item.from_json(v) for v in obj)


class Opt(Wire):
    """An `Option`: tag 0 (None) or 1 then the value; JSON null for None."""

    def __init__(self, item: Wire) -> None:
        self.item = item

    def encode(self, value: Any, out: bytearray) -> None:  # noqa: D102
        out.append(0 if value is None else 1)
        if value is not None:
            self.item.encode(value, out)

    def decode(self, buf: bytes, pos: int) -> tuple[Any, int]:  # noqa: D102
        tag = take(buf, pos, 1)[0]
        if tag > 1:
            raise DecodeError(f"option tag {tag}")
        return self.item.decode(buf, pos + 1) if tag else (None, pos + 1)

    def to_json(self, value: Any) -> Any:  # noqa: D102
        return None if value is None else self.item.to_json(value)

    def from_json(self, obj: Any) -> Any:  # noqa: D102
        return None if obj is None else self.item.from_json(obj)


class UnitEnum(Wire):
    """A fieldless Rust enum: varint index of the variant; JSON is the variant's name."""

    def __init__(self, cls: type[enum.Enum]) -> None:
        self.cls = cls
        self.members = list(cls)

    def encode(self, value: enum.Enum, out: bytearray) -> None:  # noqa: D102
        write_varint(self.members.index(value), out)

    def decode(self, buf: bytes, pos: int) -> tuple[enum.Enum, int]:  # noqa: D102
        i, pos = read_varint(buf, pos, 32)
        if i >= len(self.members):
            raise DecodeError(f"{self.cls.__name__} has no variant {i}")
        return self.members[i], pos

    def to_json(self, value: enum.Enum) -> str:  # noqa: D102
        return value.value

    def from_json(self, obj: str) -> enum.Enum:  # noqa: D102
        return self.cls(obj)


def _has_default(f: dataclasses.Field) -> bool:
    return f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING


class Struct(Wire):
    """A dataclass: its fields in order; each field's wire type comes from its annotation
    (`Annotated[T, wire]`, or the class itself for nested dataclasses and enums)."""

    def __init__(self, cls: type) -> None:
        self.cls = cls

    @property
    def fields(self) -> list[tuple[str, Wire]]:
        """(name, wire type) of each field, in order."""
        return struct_fields(self.cls)

    def encode(self, value: Any, out: bytearray) -> None:  # noqa: D102
        for name, wire in self.fields:
            wire.encode(getattr(value, name), out)

    def decode(self, buf: bytes, pos: int) -> tuple[Any, int]:  # noqa: D102
        values = {}
        for name, wire in self.fields:
            values[name], pos = wire.decode(buf, pos)
        return self.cls(**values), pos

    def to_json(self, value: Any) -> dict[str, Any]:  # noqa: D102
        return {name: wire.to_json(getattr(value, name)) for name, wire in self.fields}

    def from_json(self, obj: dict[str, Any]) -> Any:  # noqa: D102
        names = [name for name, _ in self.fields]
        if unknown := set(obj) - set(names):
            raise ValueError(f"{self.cls.__name__}: unknown keys {sorted(unknown)}")
        # a field with a default may be left out (`#[serde(default)]` on the Rust side)
        optional = {f.name for f in dataclasses.fields(self.cls) if _has_default(f)}
        if missing := [n for n in names if n not in obj and n not in optional]:
            raise ValueError(f"{self.cls.__name__}: missing keys {missing}")
        return self.cls(
            **{name: wire.from_json(obj[name]) for name, wire in self.fields if name in obj}
        )


class Newtype(Struct):
    """A one-field tuple struct (`struct M(pub T)`): encoded and written as its field."""

    def encode(self, value: Any, out: bytearray) -> None:  # noqa: D102
        self.inner.encode(getattr(value, self.name), out)

    def decode(self, buf: bytes, pos: int) -> tuple[Any, int]:  # noqa: D102
        v, pos = self.inner.decode(buf, pos)
        return self.cls(v), pos

    def to_json(self, value: Any) -> Any:  # noqa: D102
        return self.inner.to_json(getattr(value, self.name))

    def from_json(self, obj: Any) -> Any:  # noqa: D102
        return self.cls(self.inner.from_json(obj))

    @property
    def name(self) -> str:  # noqa: D102
        return self.fields[0][0]

    @property
    def inner(self) -> Wire:  # noqa: D102
        return self.fields[0][1]


class Union(Wire):
    """A Rust enum with data. Each variant is a Python class: a dataclass whose fields are
    the payload struct, a class with no fields (unit variant), or, with `wrap=True`, a
    one-field dataclass standing for a newtype variant around that field."""

    def __init__(
        self, variants: list[type], wrap: bool = False, names: dict[type, str] | None = None
    ) -> None:
        self.variants, self.wrap = variants, wrap
        self.names = [(names or {}).get(cls, cls.__name__) for cls in variants]

    def _payload(self, cls: type) -> Wire | None:
        fields = struct_fields(cls)
        if not fields:
            return None
        return Newtype(cls) if self.wrap else Struct(cls)

    def tag_of(self, value: Any) -> int:
        """The wire tag of a value's variant."""
        try:
            return self.variants.index(type(value))
        except ValueError:
            raise ValueError(f"{type(value).__name__} is not a variant") from None

    def encode(self, value: Any, out: bytearray) -> None:  # noqa: D102
        cls = type(value)
        write_varint(self.tag_of(value), out)
        if (payload := self._payload(cls)) is not None:
            payload.encode(value, out)

    def decode(self, buf: bytes, pos: int) -> tuple[Any, int]:  # noqa: D102
        tag, pos = read_varint(buf, pos, 32)
        if tag >= len(self.variants):
            raise DecodeError(f"unknown variant {tag}")
        cls = self.variants[tag]
        payload = self._payload(cls)
        return payload.decode(buf, pos) if payload else (cls(), pos)

    def to_json(self, value: Any) -> Any:  # noqa: D102
        payload = self._payload(type(value))
        name = self.names[self.tag_of(value)]
        return {name: payload.to_json(value)} if payload else name

    def from_json(self, obj: Any) -> Any:  # noqa: D102
        by_name = dict(zip(self.names, self.variants, strict=True))
        if isinstance(obj, str):
            return by_name[obj]()
        ((name, body),) = obj.items()
        payload = self._payload(by_name[name])
        assert payload is not None, name
        return payload.from_json(body)


@cache
def struct_fields(cls: type) -> list[tuple[str, Wire]]:
    """The wire type of each dataclass field, from its annotations."""
    hints = typing.get_type_hints(cls, include_extras=True)
    out = []
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        if typing.get_origin(hint) is typing.Annotated:
            wire = hint.__metadata__[0]
        elif isinstance(hint, type) and issubclass(hint, enum.Enum):
            wire = UnitEnum(hint)
        elif dataclasses.is_dataclass(hint):
            wire = Struct(hint)
        else:
            raise TypeError(f"{cls.__name__}.{f.name}: no wire type for {hint}")
        out.append((f.name, wire))
    return out


U8, U16, U32, U64 = UInt(8), UInt(16), UInt(32), UInt(64)
F32, F64 = Float("<f"), Float("<d")
BOOL = Bool()
BYTES = Bytes()
VEC3 = Seq(F32, length=3)
