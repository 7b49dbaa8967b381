"""Fixed-point formats with ``ap_fixed`` semantics, and the format file of a design.

A format is ``ap_fixed<W, I, Q, O>`` (signed; I counts the sign bit) or ``ap_ufixed<W, I, Q, O>``:
W word bits, I integer bits, so ``F = W - I`` fraction bits and an LSB of ``2^-F``. Quantization
``TRN`` truncates towards minus infinity, ``RND`` rounds half up (towards plus infinity at the tie);
overflow ``WRAP`` wraps modulo ``2^W`` codes, ``SAT`` clamps to the range's ends.

A design's formats live in one TOML file (``detector/fpga/formats/*.toml``): one table per
signal of :data:`SIGNALS` plus a ``[rom]`` table of ROM depths.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from horizon_bench.core.errors import HorizonBenchError, InvalidParameterError

FORMATS_DIR = Path(__file__).parent / "formats"
QUANT = ("TRN", "RND")
OVERFLOW = ("WRAP", "SAT")
# The numba fast path holds every exact intermediate in int64: products of two words must fit.
MAX_WORD = 31
MIN_FRAC, MAX_FRAC = -16, 40

# Signals of the datapath, in the order the fast path indexes them, with what each one carries.
SIGNALS: dict[str, str] = {
    "angle": "AHRS pitch and roll, turns (binary angle, wraps at a full turn)",
    "trig_addr": "address of the Euler sine ROM, turns (its low W bits address 2^W steps per turn)",
    "euler_trig": "sin/cos words of the Euler sine ROM",
    "btoc": "body-to-camera rotation ROM",
    "vec": "world down in body and camera frames; the pixel-scaled normal before normalization",
    "norm_sq": "squared length of the unnormalized normal",
    "dist_sq": "squared pixel distances (corner radius^2 - offset^2)",
    "rsqrt": "reciprocal square root: seed ROM, Newton iterates and intermediates",
    "normal": "unit normals in ideal pixels (prior and rotated)",
    "coord": "ideal and distorted pixel coordinates, offsets, shifts, the centre",
    "focal": "focal lengths fx, fy (px) and fy/fx",
    "inv_focal": "1/fx, 1/fy (1/px)",
    "kcoef": "distortion coefficients k1, k2",
    "norm": "normalized image coordinates x, y (undistorted and distorted)",
    "r2": "r^2 = x^2 + y^2",
    "poly": "Horner stages of 1 + k1 r^2 + k2 r^4",
    "address": "rounded pixel address (integer)",
    "rot_trig": "cos/sin words of the search's rotation-step ROM",
    "diff": "sky-minus-ground pixel difference",
    "acc": "accumulated differences of a candidate",
}
SIGNAL_INDEX = {name: i for i, name in enumerate(SIGNALS)}
ROM_KEYS = {"rsqrt_seed_bits": (3, 12), "newton_steps": (1, 4)}


@dataclass(frozen=True)
class Format:
    """One ``ap_fixed``/``ap_ufixed`` format."""

    word: int
    integer: int
    signed: bool = True
    quant: str = "RND"
    overflow: str = "SAT"

    def __post_init__(self) -> None:
        if not isinstance(self.word, int) or not 1 <= self.word <= MAX_WORD:
            raise InvalidParameterError("word", self.word, f"must be a whole number in [1, {MAX_WORD}] bits")
        if not isinstance(self.integer, int) or not MIN_FRAC <= self.word - self.integer <= MAX_FRAC:
            raise InvalidParameterError(
                "integer", self.integer, f"must leave word - integer in [{MIN_FRAC}, {MAX_FRAC}] fraction bits"
            )
        if self.quant not in QUANT:
            raise InvalidParameterError("quant", self.quant, f"must be one of {', '.join(QUANT)}")
        if self.overflow not in OVERFLOW:
            raise InvalidParameterError("overflow", self.overflow, f"must be one of {', '.join(OVERFLOW)}")

    @property
    def frac(self) -> int:
        """Fraction bits F = W - I (the LSB is 2^-F)."""
        return self.word - self.integer

    @property
    def min_code(self) -> int:
        return -(1 << (self.word - 1)) if self.signed else 0

    @property
    def max_code(self) -> int:
        return (1 << (self.word - 1)) - 1 if self.signed else (1 << self.word) - 1

    @property
    def lsb(self) -> float:
        return 2.0**-self.frac

    def value(self, code: int) -> float:
        """The real value of an integer code."""
        return code * self.lsb

    @property
    def hls(self) -> str:
        """The Vitis HLS type, e.g. ``ap_fixed<24,14,AP_RND,AP_SAT>``."""
        kind = "ap_fixed" if self.signed else "ap_ufixed"
        return f"{kind}<{self.word},{self.integer},AP_{self.quant},AP_{self.overflow}>"

    def with_word(self, word: int) -> Format:
        """The same integer bits with another word length (fraction bits change)."""
        return replace(self, word=word)


@dataclass(frozen=True)
class Design:
    """Every signal's format and the ROM depths of one datapath design."""

    name: str
    formats: dict[str, Format]
    rsqrt_seed_bits: int = 6
    newton_steps: int = 2

    def __getitem__(self, signal: str) -> Format:
        return self.formats[signal]

    def __hash__(self) -> int:
        return hash((self.name, tuple(sorted(self.formats.items())), self.rsqrt_seed_bits, self.newton_steps))

    @property
    def total_bits(self) -> int:
        """Sum of the word lengths of all signals (a rough size of the datapath)."""
        return sum(f.word for f in self.formats.values())

    def with_words(self, words: dict[str, int], name: str | None = None) -> Design:
        """The design with some signals' word lengths replaced (integer bits kept)."""
        unknown = sorted(set(words) - set(self.formats))
        if unknown:
            raise InvalidParameterError("signal", unknown[0], f"must be one of {', '.join(SIGNALS)}")
        formats = dict(self.formats)
        for sig, w in words.items():
            try:
                formats[sig] = formats[sig].with_word(int(w))
            except InvalidParameterError as exc:
                raise InvalidParameterError(f"{sig}.{exc.field}", exc.value, exc.allowed) from None
        return replace(self, formats=formats, name=name or self.name)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {s: vars(f).copy() for s, f in self.formats.items()}
        out["rom"] = {"rsqrt_seed_bits": self.rsqrt_seed_bits, "newton_steps": self.newton_steps}
        return out


def design_from_dict(data: dict[str, Any], name: str, where: str) -> Design:
    """Build a design from the format file's tables; errors name ``where`` and the field."""
    missing = [s for s in SIGNALS if s not in data]
    if missing:
        raise InvalidParameterError(f"{where}: {missing[0]}", None, "every signal needs a format table")
    unknown = sorted(set(data) - set(SIGNALS) - {"rom", "description"})
    if unknown:
        raise InvalidParameterError(f"{where}: {unknown[0]}", None, f"signals are {', '.join(SIGNALS)}, and rom")
    formats = {}
    for sig in SIGNALS:
        table = data[sig]
        extra = sorted(set(table) - {"word", "integer", "signed", "quant", "overflow"})
        if extra:
            keys = "keys are word, integer, signed, quant, overflow"
            raise InvalidParameterError(f"{where}: {sig}.{extra[0]}", None, keys)
        try:
            formats[sig] = Format(**table)
        except InvalidParameterError as exc:
            raise InvalidParameterError(f"{where}: {sig}.{exc.field}", exc.value, exc.allowed) from None
        except TypeError:
            raise InvalidParameterError(f"{where}: {sig}", table, "needs word and integer") from None
    rom = data.get("rom", {})
    for key, value in rom.items():
        if key not in ROM_KEYS:
            raise InvalidParameterError(f"{where}: rom.{key}", value, f"keys are {', '.join(ROM_KEYS)}")
        lo, hi = ROM_KEYS[key]
        if not isinstance(value, int) or not lo <= value <= hi:
            raise InvalidParameterError(f"{where}: rom.{key}", value, f"must be a whole number in [{lo}, {hi}]")
    design = Design(name, formats, **rom)
    _check_design(design, where)
    return design


def _check_design(d: Design, where: str) -> None:
    """Structural constraints the datapath relies on (beyond each format's own range)."""
    ta = d["trig_addr"]
    if not ta.signed or ta.integer != 0 or not 3 <= ta.word <= 22:
        raise InvalidParameterError(f"{where}: trig_addr", vars(ta), "must be signed, integer = 0, word in [3, 22]")
    if d["coord"].frac < 1:
        raise InvalidParameterError(f"{where}: coord.integer", d["coord"].integer, "must leave >= 1 fraction bit")
    if d["address"].frac != 0:
        raise InvalidParameterError(f"{where}: address.integer", d["address"].integer, "must equal word (an integer)")
    if d["angle"].integer > 1:
        raise InvalidParameterError(f"{where}: angle.integer", d["angle"].integer, "must be <= 1 (turns)")


def load_design(name_or_path: str | Path) -> Design:
    """A design by name (``default`` = ``detector/fpga/formats/default.toml``) or by path."""
    p = Path(name_or_path)
    if not p.suffix:
        p = FORMATS_DIR / f"{name_or_path}.toml"
    if not p.is_file():
        have = ", ".join(sorted(q.stem for q in FORMATS_DIR.glob("*.toml")))
        raise InvalidParameterError("formats", str(name_or_path), f"must be a format file or one of {have}")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise HorizonBenchError(f"{p}: malformed TOML: {exc}") from None
    return design_from_dict(data, p.stem, str(p))


def validated_design_name(name: str) -> str:
    """``name`` if it names a loadable design, else ValueError (for pydantic validators)."""
    try:
        load_design(name)
    except HorizonBenchError as exc:
        raise ValueError(str(exc)) from None
    return name
