"""Hostile input, judged from outside: whatever a user gives the command line (a mutated plan,
a bump spec, a model file, a damaged MCAP file, an output path it cannot write), hubowalk
answers with exit 0 and a valid output, 1 with a verdict, or 2 with a message naming the file
at fault, and never with a traceback.

The inputs are the shipped files mutated by hypothesis (derandomized, bounded examples: CI
judges the code, not the draw). ``HUBOWALK_HOSTILE=N`` runs N examples per test instead of the
default few dozen, to hunt for more.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import PLANS, ROOT, SHIPPED_PLANS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from hubowalk.cli import main

EXAMPLES = int(os.environ.get("HUBOWALK_HOSTILE", "0")) or None
MODEL = ROOT / "models" / "khr3.xml"
#: a short plan, so that a mutated run costs a fraction of a second
TINY_PLAN = "rate: 20\nstart_duration: 0.3\nstop_duration: 0.3\nsteps:\n  - {stride: 0.05}\n"

HOSTILE_NUMBERS = [
    "9" * 400, "-" + "9" * 400, "9" * 5000, "5.0e-324", "-5e-324", "1e308", "1e-1", "1e5",
    "-0.0", ".nan", ".inf", "-.inf", "0x10", "0o17", "1_000", "1:30", "0", "-1", "~", "''",
    "yes", "[1, 2]", "{a: 1}", "!!binary AAAA", "!!python/name:os.system", "2001-12-14",
    "&x 1", "*undefined", "1e-1e", "0.1.2", '"0.1"', "1e-10", "3.0000000001", "0.751",
    "0.899999", "4.99999", "0.2000001",
]
HOSTILE_TEXT = ["\x00", "\x07", "\x1b", "\ufeff", "\ufffe", "\t", "{", "[", "]", "}", ":",
                ": :", "- ", "&a ", "*a ", "!!int ", "? ", "%YAML 1.1\n", "---\n", "...\n",
                "\n  - {stride: 0.1, repeat: 100000}\n", "\nsteps: []\n", "\r", "\u2028",
                "\\", "'", '"', "#", "|\n", ">\n", "<<: *a\n"]
NUMBER = re.compile(r"(?<=[:,{\[] )-?[0-9][0-9.eE+-]*")


class Outcome:
    """One command's run: exit status, what it printed, and the traceback if one escaped."""

    def __init__(self, args: list[str]) -> None:
        res = CliRunner().invoke(main, [os.fspath(a) for a in args], catch_exceptions=True)
        self.args = args
        self.code = res.exit_code
        self.out = res.output  # stdout and stderr, interleaved (click >= 8.2)
        self.exception = None
        if res.exception is not None and not isinstance(res.exception, SystemExit):
            self.exception = res.exception

    def __repr__(self) -> str:
        kind = f" {type(self.exception).__name__}: {self.exception}" if self.exception else ""
        return f"hubowalk {' '.join(map(str, self.args))} -> {self.code}{kind}\n{self.out[-600:]}"

    def clean(self, *names: str | os.PathLike, allowed=(0, 1, 2)) -> "Outcome":
        """No traceback, an allowed exit status, and on exit 2 a message naming one of
        ``names`` (the file at fault)."""
        assert self.exception is None, repr(self)
        assert "Traceback" not in self.out, repr(self)
        assert self.code in allowed, repr(self)
        if self.code == 2 and names:
            text = self.out
            assert any(os.path.basename(os.fspath(n)) in text or os.fspath(n) in text
                       for n in names), repr(self)
        return self


def cli(*args) -> Outcome:
    return Outcome([os.fspath(a) for a in args])


def mcap_ok(path: Path) -> bool:
    """An MCAP file the mcap package reads to the end, CRCs checked, with a summary."""
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        for _ in reader.iter_messages():
            pass
        return reader.get_summary() is not None


# ---------------------------------------------------------------------- plans

def _encoded(draw, text: str, flip: bool) -> bytes:
    """The text as bytes (lone surrogates kept), one bit of one byte flipped if ``flip``."""
    data = text.encode("utf-8", "surrogatepass")
    if flip:
        at = draw(st.integers(0, len(data) - 1))
        data = data[:at] + bytes([data[at] ^ (1 << draw(st.integers(0, 7)))]) + data[at + 1:]
    return data


@st.composite
def mutated_plan(draw) -> bytes:
    """A shipped plan with one hostile edit: a number replaced, a character inserted, a byte
    flipped, the text cut short, deep nesting appended, or a key added."""
    text = Path(draw(st.sampled_from(SHIPPED_PLANS))).read_text(encoding="utf-8")
    kind = draw(st.sampled_from(["number", "number", "char", "byte", "cut", "nest", "key"]))
    if kind == "number":
        spots = list(NUMBER.finditer(text))
        m = spots[draw(st.integers(0, len(spots) - 1))]
        value = draw(st.one_of(st.sampled_from(HOSTILE_NUMBERS),
                               st.floats(allow_nan=False).map(repr),
                               st.integers(-10**30, 10**30).map(str)))
        text = text[:m.start()] + value + text[m.end():]
    elif kind == "char":
        at = draw(st.integers(0, len(text)))
        text = text[:at] + draw(st.sampled_from(HOSTILE_TEXT)) + text[at:]
    elif kind == "cut":
        text = text[:draw(st.integers(0, len(text)))]
    elif kind == "nest":
        depth = draw(st.sampled_from([50, 1000, 3000]))
        text += "\nx: " + draw(st.sampled_from(["[", "{a: ", "- "])) * depth + "\n"
    elif kind == "key":
        key = draw(st.sampled_from(["rate", "start_duration", "stop_duration", "height",
                                    "foot_spacing", "terrain", "crossing", "model", "defaults",
                                    "first_swing", "name", "steps", "periods", "pelvis"]))
        value = draw(st.sampled_from(HOSTILE_NUMBERS + ["balanced", "paper",
                                                        "[{x: 0, height: 0.1}]",
                                                        "[{x: 0.84, height: 5e-324}]",
                                                        "/no/such.xml", "[[[]]]"]))
        text = f"{key}: {value}\n" + text
    return _encoded(draw, text, flip=kind == "byte")


@settings(max_examples=EXAMPLES or 80, suppress_health_check=[HealthCheck.too_slow,
                                                             HealthCheck.function_scoped_fixture])
@given(data=mutated_plan())
def test_a_mutated_plan_is_checked_or_refused_with_its_file_line_and_key(data, tmp_path_factory):
    """`check continuity` on a plan: 0 (every plan that loads is C1, exactly and sampled) or
    2 naming the plan, never 1 for a plan hubowalk itself generates, never a traceback."""
    d = tmp_path_factory.mktemp("plan")
    plan = d / "hostile.yaml"
    plan.write_bytes(data)
    cli("check", "continuity", plan).clean(plan, allowed=(0, 2))


@settings(max_examples=EXAMPLES or 12, suppress_health_check=[HealthCheck.too_slow,
                                                             HealthCheck.function_scoped_fixture])
@given(data=mutated_plan())
def test_a_mutated_plan_is_planned_into_a_valid_file_or_refused(data, tmp_path_factory):
    d = tmp_path_factory.mktemp("plan")
    plan, out = d / "hostile.yaml", d / "out.mcap"
    plan.write_bytes(data)
    res = cli("plan", plan, "-o", out, "--rate", "10").clean(plan, allowed=(0, 2))
    if res.code == 0:
        assert mcap_ok(out)
        cli("check", "continuity", out).clean(out, allowed=(0,))
    else:
        assert not out.exists()
    # nothing else left behind: no partial file, no lock
    assert sorted(os.listdir(d)) == sorted([plan.name] + ([out.name] if res.code == 0 else []))


# ---------------------------------------------------------------------- bumps

BUMP_NUMBERS = ["0", "-0", "5e-324", "-5e-324", "1e308", "-1e308", "nan", "inf", "-inf",
                "0.84", "0.27", "-0.03", "0.5", "0.51", "-0.5", "1e-12", "0x1p-3", "", " ",
                "1e400", "0.0", "x", "1,2", "=", "3.0e-1"]


@st.composite
def bump_spec(draw) -> str:
    """Mostly a plausible bump (x and height, sometimes y, length, width), with hostile
    values, unknown keys or junk now and then."""
    hostile = st.one_of(st.sampled_from(BUMP_NUMBERS), st.floats().map(repr))

    def value(lo, hi):
        return draw(st.one_of(st.floats(lo, hi).map(lambda v: f"{v:.3f}"), hostile)
                    if draw(st.integers(0, 3)) == 0 else st.floats(lo, hi).map(
                        lambda v: f"{v:.3f}"))

    parts = []
    if draw(st.integers(0, 9)):
        parts.append(f"x={value(-3.0, 3.0)}")
    if draw(st.integers(0, 9)):
        parts.append(f"height={value(-0.1, 0.1)}")
    for key, lo, hi in (("y", -1.0, 1.0), ("length", 0.0, 1.0), ("width", 0.0, 1.0)):
        if draw(st.booleans()):
            parts.append(f"{key}={value(lo, hi)}")
    if not draw(st.integers(0, 4)):
        parts.append(draw(st.sampled_from(["x", "=", "height", "x==1", ",,", "y=1=2",
                                           "depth=0.1", "X=1", "=0.1"])))
    return ",".join(draw(st.permutations(parts)) if parts else parts)


@settings(max_examples=EXAMPLES or 30, suppress_health_check=[HealthCheck.too_slow,
                                                             HealthCheck.function_scoped_fixture])
@given(spec=bump_spec())
def test_a_hostile_bump_is_simulated_or_refused_naming_the_option(spec, tmp_path_factory):
    d = tmp_path_factory.mktemp("bump")
    plan, out = d / "tiny.yaml", d / "out.mcap"
    plan.write_text(TINY_PLAN)
    res = cli("simulate", plan, "-o", out, "--bump", spec, "--settle", "0").clean("--bump")
    if res.code in (0, 1):
        assert mcap_ok(out)
    else:
        assert "--bump" in res.out and not out.exists()


@pytest.mark.parametrize("spec", ["x=0,height=0.05", "x=0.1,height=0.02,width=0.1,y=0.09",
                                  "x=-0.1,height=-0.02", "x=0.84,height=5e-324",
                                  "x=1e308,height=0.27", "x=0.84,height=0.27,length=-1"])
def test_a_bump_under_the_starting_feet_or_absurd_is_refused(spec, tmp_path):
    plan, out = tmp_path / "tiny.yaml", tmp_path / "out.mcap"
    plan.write_text(TINY_PLAN)
    res = cli("simulate", plan, "-o", out, "--bump", spec).clean("--bump", allowed=(2,))
    assert spec in res.out and not out.exists()


# ---------------------------------------------------------------------- models

XML_EDITS = [
    (r'<actuator>.*?</actuator>', ''),                   # no actuators
    (r'<position [^>]*joint="LKN"[^>]*/>', ''),          # one actuator missing
    (r'<site [^>]*name="left_ft"[^>]*/>', ''),           # no F/T site
    (r'<sensor>.*?</sensor>', ''),                       # no sensors
    (r'name="RAP"', 'name="RAPX"'),                      # a leg joint renamed
    (r'<freejoint[^>]*/>', ''),                          # no free joint
    (r'axis="0 1 0"', 'axis="0 0 1"'),                   # a wrong axis
    (r'</mujoco>', ''),                                  # cut short
    (r'<mujoco', '<mujoco><include file="nowhere.xml"/'),
    (r'mass="[0-9.]+"', 'mass="-1"'),
    (r'mass="[0-9.]+"', 'mass="1e400"'),
    (r'size="[0-9. ]+"', 'size="0 0 0"'),
    (r'range="[-0-9. ]+"', 'range="5 -5"'),
    (r'<geom ', '<geom type="mesh" mesh="nothing" '),
]


@st.composite
def mutated_model(draw) -> bytes:
    text = MODEL.read_text(encoding="utf-8")
    kind = draw(st.sampled_from(["edit", "edit", "byte", "cut"]))
    if kind == "edit":
        pattern, repl = draw(st.sampled_from(XML_EDITS))
        text = re.sub(pattern, repl, text, count=draw(st.sampled_from([0, 1])), flags=re.S)
        return text.encode()
    data = text.encode()
    if kind == "cut":
        return data[:draw(st.integers(0, len(data)))]
    at = draw(st.integers(0, len(data) - 1))
    return data[:at] + bytes([draw(st.integers(0, 255))]) + data[at + 1:]


@settings(max_examples=EXAMPLES or 20, suppress_health_check=[HealthCheck.too_slow,
                                                             HealthCheck.function_scoped_fixture])
@given(data=mutated_model(), command=st.sampled_from(["plan", "simulate"]))
def test_a_mutated_model_works_or_is_refused_naming_the_model_file(data, command,
                                                                  tmp_path_factory):
    d = tmp_path_factory.mktemp("model")
    plan, model, out = d / "tiny.yaml", d / "robot.xml", d / "out.mcap"
    plan.write_text(TINY_PLAN)
    model.write_bytes(data)
    extra = ["--rate", "10"] if command == "plan" else ["--settle", "0"]
    res = cli(command, plan, "-o", out, "--model", model, *extra).clean(model)
    if res.code in (0, 1):
        assert mcap_ok(out)
    else:
        assert not out.exists()


# ---------------------------------------------------------------------- MCAP files

@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """A plan's MCAP file and a run's, with what `export csv` makes of them undamaged."""
    d = tmp_path_factory.mktemp("logs")
    plan = d / "tiny.yaml"
    plan.write_text(TINY_PLAN)
    files = {}
    for kind in ("plan", "simulate"):
        out = d / f"{kind}.mcap"
        extra = ["--settle", "0"] if kind == "simulate" else []
        cli(kind, plan, "-o", out, *extra).clean(allowed=(0,))
        csvs = d / f"{kind}.csv"
        cli("export", "csv", out, "-o", csvs).clean(allowed=(0,))
        files[kind] = (out, {p.name: p.read_bytes() for p in csvs.iterdir()})
    return files


@st.composite
def damaged(draw, size: int) -> tuple[str, list[tuple[int, int]], int | None]:
    kind = draw(st.sampled_from(["flip", "flip", "cut", "empty", "text", "zeros"]))
    flips = []
    cut = None
    if kind == "flip":
        for _ in range(draw(st.integers(1, 3))):
            flips.append((draw(st.integers(0, size - 1)), draw(st.integers(1, 255))))
    elif kind == "cut":
        cut = draw(st.integers(0, size - 1))
    return kind, flips, cut


def _damage(data: bytes, kind: str, flips, cut) -> bytes:
    if kind == "empty":
        return b""
    if kind == "text":
        return b"steps:\n  - {stride: 0.1}\n"
    if kind == "zeros":
        return bytes(len(data))
    if kind == "cut":
        return data[:cut]
    buf = bytearray(data)
    for at, mask in flips:
        buf[at] ^= mask
    return bytes(buf)


@settings(max_examples=EXAMPLES or 40, suppress_health_check=[HealthCheck.too_slow,
                                                             HealthCheck.function_scoped_fixture])
@given(data=st.data(), which=st.sampled_from(["plan", "simulate"]),
       command=st.sampled_from(["export", "export", "check"]))
def test_a_damaged_mcap_is_an_error_naming_it_never_changed_data(data, which, command, logs,
                                                                tmp_path_factory):
    """Exit 2 naming the file, or (a byte the reader never uses) exactly the undamaged data."""
    src, csvs = logs[which]
    original = src.read_bytes()
    kind, flips, cut = data.draw(damaged(len(original)))
    d = tmp_path_factory.mktemp("damaged")
    bad = d / "damaged.mcap"
    bad.write_bytes(_damage(original, kind, flips, cut))
    if command == "export":
        res = cli("export", "csv", bad, "-o", d / "csv").clean(bad, allowed=(0, 2))
        if res.code == 0:  # a byte the reader never uses, or none: the data unchanged
            got = {p.name: p.read_bytes() for p in (d / "csv").iterdir()}
            assert got == csvs, f"{kind} {cut}: exit 0 with changed data"
    else:
        res = cli("check", "continuity", bad).clean(bad, allowed=(0, 2))


def test_a_flipped_byte_in_a_message_is_an_error_not_changed_numbers(logs, tmp_path):
    """One byte of the pelvis height changed in a message of an uncompressed chunk: the
    chunk's CRC (which the mcap package checks, as the premise shows) no longer matches, so
    `export csv` must exit 2, never write the changed number."""
    import struct

    from mcap.reader import make_reader as reader_of

    src, csvs = logs["plan"]
    plain = tmp_path / "plain.mcap"
    _rewrite(src, plain, compressed=False)
    with open(plain, "rb") as fh:
        first = next(m for _, c, m in reader_of(fh).iter_messages(topics=["/plan/pelvis"]))
    z = _through_protobuf_value(plain, first.data)
    data = bytearray(plain.read_bytes())
    at = data.index(struct.pack("<d", z)) + 6    # a high mantissa byte of the pelvis z
    data[at] ^= 0x10
    bad = tmp_path / "flipped.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(Exception, match="(?i)crc"):
        mcap_ok(bad)
    res = cli("export", "csv", bad, "-o", tmp_path / "csv").clean(bad, allowed=(0, 2))
    assert res.code == 2, "exit 0 with a changed number"


def _through_protobuf_value(path: Path, data: bytes) -> float:
    """The pelvis z of one /plan/pelvis message (protobuf PoseInFrame or JSON)."""
    with open(path, "rb") as fh:
        schema, _, _ = next(make_reader(fh).iter_messages(topics=["/plan/pelvis"]))
    seen: dict = {}
    if schema.encoding == "protobuf":
        _through_protobuf(schema, data, lambda m: seen.update(m) or m)
    else:
        seen = json.loads(data)
    return float(seen["pose"]["position"]["z"])


# ---------------------------------------------------------------------- output paths

def test_output_paths_that_cannot_be_written_are_refused_before_the_work(logs, tmp_path):
    plan = PLANS / "fig5_crossing.yaml"
    src, _ = logs["simulate"]
    cli("plan", plan, "-o", "").clean("-o", allowed=(2,))
    cli("simulate", plan, "-o", "").clean("-o", allowed=(2,))
    cli("plot", src, "-o", "").clean("-o", allowed=(2,))
    cli("render", src, "-o", "").clean("-o", allowed=(2,))
    cli("export", "csv", src, "-o", "").clean("-o", allowed=(2,))
    cli("plan", plan, "-o", tmp_path).clean(tmp_path, allowed=(2,))
    cli("plan", plan, "-o", tmp_path / "no" / "dir" / "x.mcap").clean("x.mcap", allowed=(2,))
    # a directory no one may write in, even root: /sys (where there is one)
    unwritable = Path("/sys")
    try:
        (unwritable / "hubowalk-probe").open("w").close()
        writable = True
    except OSError:
        writable = False
    if unwritable.is_dir() and not writable:
        for args in (("plan", plan), ("simulate", plan), ("plot", src), ("render", src),
                     ("export", "csv", src)):
            out = unwritable / ("x.png" if args[0] in ("plot", "render") else "x.mcap")
            cli(*args, "-o", out).clean(out, allowed=(2,))
    if os.geteuid() == 0:
        return  # root writes in any directory: the permission cases cannot be staged
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        for args in (("plan", plan), ("plot", src), ("render", src), ("export", "csv", src)):
            out = ro / ("x.png" if args[0] in ("plot", "render") else "x.mcap")
            if args[0] == "export":
                out = ro / "csv"
            cli(*args, "-o", out).clean(out, allowed=(2,))
        assert os.listdir(ro) == []
    finally:
        ro.chmod(0o755)


def test_seed_with_roughness_zero_blames_the_option(tmp_path):
    plan = tmp_path / "tiny.yaml"
    plan.write_text(TINY_PLAN)
    res = cli("simulate", plan, "-o", tmp_path / "x.mcap", "--seed", "3", "--roughness", "0")
    res.clean("--roughness", allowed=(2,))
    assert "--roughness" in res.out and str(plan) not in res.out


def test_a_missing_optional_package_is_named(logs, tmp_path, monkeypatch):
    """Pillow for .png/.gif, matplotlib for plot: exit 2 saying what to install."""
    import builtins

    real = builtins.__import__

    def no(name, *a, **k):
        if name.split(".")[0] in ("PIL", "matplotlib", "imageio_ffmpeg"):
            raise ModuleNotFoundError(f"No module named {name!r}")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no)
    src, _ = logs["simulate"]
    for command, out in (("render", "x.png"), ("render", "x.gif"), ("render", "x.mp4"),
                         ("plot", "x.png")):
        res = cli(command, src, "-o", tmp_path / out).clean(allowed=(2,))
        assert "pip install" in res.out, res
    assert os.listdir(tmp_path) == []


# ---------------------------------------------------------------------- continuity

_PROTO_CLASSES: dict = {}


def _through_protobuf(schema, data: bytes, change) -> bytes:
    """Decode a protobuf message with the file's own descriptors (google.protobuf alone),
    pass it through ``change`` as a dict, encode it again."""
    from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory

    key = (schema.name, schema.data)
    if key not in _PROTO_CLASSES:
        fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
        pool = descriptor_pool.DescriptorPool()
        for fd in fds.file:
            pool.Add(fd)
        _PROTO_CLASSES[key] = message_factory.GetMessageClass(
            pool.FindMessageTypeByName(schema.name))
    cls = _PROTO_CLASSES[key]
    msg = json_format.MessageToDict(cls.FromString(data), preserving_proto_field_name=True,
                                   always_print_fields_with_no_presence=True)
    return json_format.ParseDict(change(msg), cls()).SerializeToString()


def _rewrite(src: Path, dst: Path, change=None, compressed: bool = True,
             topics: tuple[str, ...] = ()) -> None:
    """Copy an MCAP file with the mcap package alone (schemas, channels, messages,
    attachments, metadata), passing each message (JSON, or protobuf decoded with the file's
    own descriptors) of ``topics`` through ``change(topic, i, msg)``; the others are copied
    as they are."""
    from mcap.writer import CompressionType, Writer

    with open(src, "rb") as fh, open(dst, "wb") as out:
        reader = make_reader(fh)
        w = Writer(out) if compressed else Writer(out, compression=CompressionType.NONE)
        w.start()
        schemas, channels, counts = {}, {}, {}
        for schema, channel, message in reader.iter_messages():
            if schema.id not in schemas:
                schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = w.register_channel(channel.topic,
                                                          channel.message_encoding,
                                                          schemas[schema.id])
            i = counts[channel.topic] = counts.get(channel.topic, -1) + 1
            if change is None or channel.topic not in topics:
                data = message.data
            elif schema.encoding == "protobuf":
                data = _through_protobuf(schema, message.data,
                                         lambda m, topic=channel.topic, i=i: change(topic, i, m))
            else:
                data = json.dumps(change(channel.topic, i, json.loads(message.data))).encode()
            w.add_message(channels[channel.id], message.log_time, data, message.publish_time)
        fh.seek(0)
        for a in make_reader(fh).iter_attachments():
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        fh.seek(0)
        for m in make_reader(fh).iter_metadata():
            w.add_metadata(m.name, dict(m.metadata))
        w.finish()


@pytest.mark.parametrize("rate", ["10", "100"])
def test_a_plan_file_is_judged_exactly_and_a_planted_jump_or_kink_is_caught(rate, tmp_path):
    """A file of `hubowalk plan` at a rate far too low for the sampled check (10 Hz: the
    double support is shorter than a sample) passes, as its plan does; the same file with
    one pelvis sample moved by 1 mm, or the ankle bent from a sample on, fails at that time."""
    plan, out = PLANS / "side_step.yaml", tmp_path / "p.mcap"
    cli("plan", plan, "-o", out, "--rate", rate).clean(allowed=(0,))
    cli("check", "continuity", out).clean(allowed=(0,))
    same = tmp_path / "same.mcap"
    _rewrite(out, same)
    cli("check", "continuity", same).clean(allowed=(0,))
    k = 3 * int(rate) // 2

    def jump(topic, i, m):
        if topic == "/plan/pelvis" and i == k:
            m["pose"]["position"]["x"] += 0.001
        return m

    def kink(topic, i, m):
        if topic == "/plan/ankle/left" and i >= k:
            m["pose"]["position"]["z"] += 0.01 * (i - k) / float(rate)
        return m

    for name, change, signal in (("jump", jump, "/plan/pelvis.x"),
                                 ("kink", kink, "/plan/ankle/left.z")):
        bad = tmp_path / f"{name}.mcap"
        _rewrite(out, bad, change, topics=(signal.rsplit(".", 1)[0],))
        res = cli("check", "continuity", bad).clean(allowed=(1,))
        assert signal in res.out, res


# ---------------------------------------------------------------------- limits, locks

def test_a_plan_too_large_for_the_machine_is_refused_up_front_saying_how_large(tmp_path):
    """80,000 s at 100 kHz: 8e9 samples, about 136 TB in memory. Refused before any work,
    by `plan`, `simulate` and `check continuity` alike, with the size named."""
    plan = tmp_path / "huge.yaml"
    plan.write_text("rate: 100000\nsteps:\n  - {stride: 0.0, repeat: 100000}\n")
    for args in (("plan", plan, "-o", tmp_path / "x.mcap"),
                 ("simulate", plan, "-o", tmp_path / "x.mcap", "--control-period", "0.001"),
                 ("check", "continuity", plan)):
        res = cli(*args).clean(plan, allowed=(2,))
        assert "too large" in res.out and "samples" in res.out and "TB" in res.out, res
    assert os.listdir(tmp_path) == [plan.name]


def test_a_second_run_on_the_same_output_is_refused_while_the_first_writes(tmp_path):
    from hubowalk.cli import _exclusive

    out = tmp_path / "walk.mcap"
    with _exclusive(os.fspath(out)):            # a first run, still writing
        res = cli("plan", PLANS / "fig5_crossing.yaml", "-o", out).clean(out, allowed=(2,))
        assert "another hubowalk run" in res.out
        assert not out.exists()
    cli("plan", PLANS / "fig5_crossing.yaml", "-o", out).clean(allowed=(0,))  # then free
    assert mcap_ok(out) and sorted(os.listdir(tmp_path)) == ["walk.mcap"]


@st.composite
def random_plan(draw):
    """Plans with short phases: periods from 0.2 s, double support up to 90 %, start and stop
    from 0.1 s, sampled from 20 Hz (a phase may last less than a sample)."""
    from hubowalk.plan import Plan, Step

    steps = []
    for _ in range(draw(st.integers(1, 4))):
        period = draw(st.floats(0.2, 3.0))
        dsp = draw(st.floats(0.0, 0.9))
        if period * (1 - dsp) < 0.1 or dsp < 1e-6:
            dsp = 0.0
        steps.append(Step(period=period, dsp_ratio=dsp, stride=draw(st.floats(-0.3, 0.5)),
                          side=draw(st.floats(0.0, 0.2)), turn=draw(st.floats(-0.7, 0.7)),
                          lift=draw(st.floats(0.0, 0.1))))
    return Plan(steps=tuple(steps), rate=draw(st.sampled_from([20.0, 50.0, 100.0, 200.0])),
                start_duration=draw(st.floats(0.1, 2.0)),
                stop_duration=draw(st.floats(0.1, 2.0)))


@settings(max_examples=EXAMPLES or 60, suppress_health_check=[HealthCheck.too_slow])
@given(plan=random_plan(), where=st.floats(0.05, 0.95))
def test_the_sampled_check_passes_what_the_exact_check_proves_and_catches_a_plant(plan, where):
    """The sampled check never flags a plan the exact check proves C1 (phases too short to
    judge from samples are left to the exact check, and said so), and it catches a 1 mm jump
    or a 0.05 m/s kink planted in the pelvis height, which the paper holds constant."""
    import numpy as np

    from hubowalk.continuity import check_pieces, check_samples, short_phases
    from hubowalk.gait import CHANNELS, generate

    traj = generate(plan)
    assert all(r.ok for r in check_pieces(traj.pieces, CHANNELS))
    short = short_phases(traj.pieces.t_start.tolist() + [traj.pieces.end], 1.0 / plan.rate)
    signals = {c: traj.pos[:, i] for i, c in enumerate(CHANNELS)}
    bad = [r for r in check_samples(traj.t, signals, short) if not r.ok]
    assert not bad, bad
    z = traj.pos[:, CHANNELS.index("pelvis.z")]
    assert np.ptp(z) < 1e-12                       # the premise: a flat pelvis height
    k = int(where * (len(traj.t) - 8)) + 4
    t_mid = 0.5 * (traj.t[k - 1] + traj.t[k])
    if any(a <= t_mid <= b for a, b in short):
        return
    jump = z + np.where(np.arange(len(z)) >= k, 0.001, 0.0)
    kink = z + np.maximum(traj.t - traj.t[k - 1], 0.0) * 0.05
    for planted in (jump, kink):
        (r,) = check_samples(traj.t, {"z": planted}, short)
        assert not r.ok, r


# ---------------------------------------------------------------------- sweep files

SWEEPS = sorted((ROOT / "sweeps").glob("*.yaml"))


@st.composite
def mutated_sweep(draw) -> bytes:
    """A shipped sweep file with one hostile edit, as for plans."""
    text = Path(draw(st.sampled_from(SWEEPS))).read_text(encoding="utf-8")
    kind = draw(st.sampled_from(["number", "char", "byte", "cut", "nest", "key"]))
    if kind == "number" and list(NUMBER.finditer(text)):
        spots = list(NUMBER.finditer(text))
        m = spots[draw(st.integers(0, len(spots) - 1))]
        text = text[:m.start()] + draw(st.sampled_from(HOSTILE_NUMBERS)) + text[m.end():]
    elif kind == "char":
        at = draw(st.integers(0, len(text)))
        text = text[:at] + draw(st.sampled_from(HOSTILE_TEXT)) + text[at:]
    elif kind == "cut":
        text = text[:draw(st.integers(0, len(text)))]
    elif kind == "nest":
        text += "\nx: " + "[" * draw(st.sampled_from([50, 1000, 3000])) + "\n"
    elif kind == "key":
        key = draw(st.sampled_from(["plans", "seeds", "roughness", "disable", "options", "log",
                                    "name", "workers"]))
        text = f"{key}: {draw(st.sampled_from(HOSTILE_NUMBERS + ['[nowhere.yaml]']))}\n" + text
    return _encoded(draw, text, flip=kind == "byte")


@settings(max_examples=EXAMPLES or 30, suppress_health_check=[HealthCheck.too_slow,
                                                             HealthCheck.function_scoped_fixture])
@given(data=mutated_sweep())
def test_a_mutated_sweep_file_is_read_or_refused_with_its_file(data, tmp_path_factory):
    """The sweep file is read (not run here: a hostile one may ask for 10^30 runs) or
    refused, by the reader and by `hubowalk sweep`, with exit 2 naming it."""
    from hubowalk.errors import HubowalkError
    from hubowalk.sweep import parse_sweep

    d = tmp_path_factory.mktemp("sweep")
    shutil.copytree(PLANS, d / "plans")          # the shipped sweeps name ../plans/...
    (d / "sweeps").mkdir()
    sweep = d / "sweeps" / "hostile.yaml"
    sweep.write_bytes(data)
    try:
        parse_sweep(data.decode("utf-8"), os.fspath(sweep))
    except (UnicodeDecodeError, HubowalkError):
        cli("sweep", sweep, "-o", d / "out").clean(sweep, allowed=(2,))


def test_the_plan_zmp_in_slices_with_a_bar_is_the_zmp_in_one_go(monkeypatch):
    """`plan` on a terminal computes the ZMP in slices to show progress: the same numbers."""
    import numpy as np

    from hubowalk import cli as cli_module
    from hubowalk.gait import generate
    from hubowalk.joints import gait_config, plan_joints
    from hubowalk.model import RobotModel
    from hubowalk.plan import load_plan
    from hubowalk.zmp import plan_zmp

    plan, model = load_plan(PLANS / "turning.yaml"), RobotModel.load()
    traj = generate(plan, config=gait_config(plan, model))
    joints = plan_joints(model, traj)
    monkeypatch.setattr(type(cli_module.err_console), "is_terminal", property(lambda s: True))
    sliced = cli_module._zmp_with_progress(model, traj, joints, chunk=333)
    assert len(traj.t) > 3 * 333
    assert np.array_equal(sliced, plan_zmp(model, traj, joints))


def test_inputs_that_never_end_are_refused_not_read(tmp_path):
    """/dev/zero and a named pipe: read, they would never end (or never start)."""
    fifo = tmp_path / "pipe.mcap"
    os.mkfifo(fifo)
    plan = tmp_path / "pipe.yaml"
    os.mkfifo(plan)
    ends = [p for p in (Path("/dev/zero"),) if p.exists()]
    for bad in ends + [fifo, plan]:
        for args in (("check", "continuity", bad), ("export", "csv", bad, "-o", tmp_path / "c"),
                     ("plot", bad, "-o", tmp_path / "x.png"),
                     ("render", bad, "-o", tmp_path / "x.png"),
                     ("plan", bad, "-o", tmp_path / "x.mcap"),
                     ("simulate", bad, "-o", tmp_path / "x.mcap")):
            res = cli(*args).clean(bad, allowed=(2,))
            assert "regular file" in res.out, res


def test_a_plan_with_too_many_bumps_is_refused(tmp_path):
    plan = tmp_path / "bumpy.yaml"
    plan.write_text("terrain:\n" + "".join(f"  - {{x: {1 + 0.01 * i:.2f}, height: -0.01, "
                                           "length: 0.005, width: 0.005}\n" for i in range(201))
                    + "steps:\n  - {stride: 0.1}\n")
    res = cli("simulate", plan, "-o", tmp_path / "x.mcap").clean(plan, allowed=(2,))
    assert "at most 200" in res.out and "terrain" in res.out
