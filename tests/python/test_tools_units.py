"""Small pieces of the tools, one by one: the messages a user reads for bad
input, the edges of each rule, the formats. Written to kill the mutants
mutmut found alive (tests/mutation/mutate-py): each case is a behaviour a
user or another tool relies on."""
import math
import re
from pathlib import Path

import can
import numpy as np
import pytest

from epac_tools import cli, design, gains, model
from epac_tools.errors import BadInput
from epac_tools.model import PAPER, Params
from epac_tools.protocol import (BROADCAST_NODE, Protocol, ProtocolError, check_node,
                                 format_id)
from epac_tools.scenario import ScenarioError, parse_scenario

PROTO = Protocol()


# ---------------------------------------------------------------------------
# scenarios: the messages, word for word (the SIL prints the same specs)

@pytest.mark.parametrize("spec, message", [
    ("cosine", "scenario 'cosine': unknown kind (expected sine, square, step or file:PATH)"),
    ("sine-1", "scenario 'sine-1': unknown kind (expected sine, square, step or file:PATH)"),
    ("sine:1:2:3", "scenario 'sine:1:2:3': too many parameters (at most 2)"),
    ("sine:x", "scenario 'sine:x': parameter 1 is not a finite number"),
    ("square:1:inf", "scenario 'square:1:inf': parameter 2 is not a finite number"),
    ("step::1", "scenario 'step::1': parameter 1 is not a finite number"),
    ("sine:1:0", "scenario 'sine:1:0': OMEGA must be > 0 rad/s"),
    ("square:1:-2", "scenario 'square:1:-2': PERIOD must be > 0 s"),
    ("file:", "scenario 'file:': missing path"),
])
def test_scenario_errors_say_what_is_wrong(spec, message):
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(spec)
    assert str(exc.value) == message


def test_scenario_values_and_texts():
    st = parse_scenario("step:2:0.25")
    assert st(0.2499) == (0.0, 0.0) and st(0.25) == (2.0, 0.0) and st(9.0) == (2.0, 0.0)
    assert st.text == "vd = 0 before 0.25 s, then 2 m/s; vd_dot = 0"
    assert parse_scenario("step")(0.5) == (1.0, 0.0) and parse_scenario("step")(0.49) == \
        (0.0, 0.0)
    sq = parse_scenario("square:3:4")
    assert sq(1.999) == (3.0, 0.0) and sq(2.0) == (-3.0, 0.0) and sq(-0.5) == (-3.0, 0.0)
    assert sq.text == ("vd = +3 m/s for the first half of each 4 s period, then -3; "
                       "vd_dot = 0")
    sn = parse_scenario("sine:2:3")
    assert sn.text == "vd = 2 sin(3 t) m/s, vd_dot = 6 cos(3 t) m/s^2"
    assert sn(0.0) == (0.0, 6.0)
    assert parse_scenario("sine")(math.pi / 20) == pytest.approx((10.0, 0.0), abs=1e-12)


@pytest.mark.parametrize("text, message", [
    ("", "{p}: empty file (expected a header line and data rows)"),
    ("\n", "{p}:1: expected a header line (t,vd[,vd_dot])"),
    ("0,1\n1,2\n", "{p}:1: expected a header line (t,vd[,vd_dot]), found numbers"),
    ("t,vd\n", "{p}: no data rows after the header"),
    ("t,vd\n0,x\n", "{p}:2: bad number in column 2"),
    ("t,vd\nx,1\n", "{p}:2: bad number in column 1"),
    ("t,vd\n0,1,2,3\n", "{p}:2: expected 2 or 3 columns (t,vd[,vd_dot]), found 4"),
    ("t,vd\n0\n", "{p}:2: expected 2 or 3 columns (t,vd[,vd_dot]), found 1"),
    ("t,vd\n0,1\n1,2,3\n", "{p}:3: expected 2 columns like the first row, found 3"),
    ("t,vd\n1,1\n0.5,2\n", "{p}:3: t = 0.5 is not greater than the previous t = 1.0"),
])
def test_scenario_file_errors_name_file_and_line(tmp_path, text, message):
    p = tmp_path / "s.csv"
    p.write_text(text)
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(f"file:{p}")
    assert str(exc.value) == message.format(p=p)


def test_scenario_file_values(tmp_path):
    p = tmp_path / "s.csv"
    p.write_text("t,vd,vd_dot\n\n0,0,1\n\n2,4,3\n")       # blank lines are skipped
    f = parse_scenario(f"file:{p}")
    assert f(1.0) == (2.0, 2.0) and f(0.0) == (0.0, 1.0) and f(2.0) == (4.0, 3.0)
    assert f(-1.0) == (0.0, 0.0) and f(3.0) == (4.0, 0.0)
    one = tmp_path / "one.csv"
    one.write_text("t,vd\n0.5,7\n")
    g = parse_scenario(f"file:{one}")
    assert g(0.0) == (7.0, 0.0) and g(0.5) == (7.0, 0.0) and g(1.0) == (7.0, 0.0)
    assert parse_scenario(f"file:{one}").text == f"file {one}"
    with pytest.raises(ScenarioError, match=r"nope.csv: cannot open: No such file"):
        parse_scenario(f"file:{tmp_path / 'nope.csv'}")


# ---------------------------------------------------------------------------
# model: the rules at their edges, the text formats

def test_validate_edges_and_messages():
    model.validate(PAPER.replace(sigma1=0.0, sigma2=0.0, kba=0.0, fs=50.0, fc=50.0))
    cases = [
        (dict(sigma1=-1e-12), "sigma1 (bristle damping) must be >= 0 N*s/m, got -1e-12"),
        (dict(kba=1.0), "kba (break-away ratio z_ba = k_ba*z_ss, eq. (24); 0 <= k_ba < 1) "
                        "must be in [0, 1), got 1.0"),
        (dict(kba=-0.1), "must be in [0, 1), got -0.1"),
        (dict(fs=49.0), "fs (static friction, 49.0 N) must be >= fc (Coulomb friction, "
                        "50.0 N)"),
        (dict(m="ten"), "m: not a number: 'ten'"),
        (dict(gamma=math.inf), "gamma (adaptation gain) must be finite, got inf"),
        (dict(vs=0.0), "vs (Stribeck velocity, eq. (23)) must be > 0 m/s, got 0.0"),
    ]
    for change, message in cases:
        with pytest.raises(ValueError) as exc:
            model.validate(PAPER.replace(**change))
        assert message in str(exc.value), (change, str(exc.value))


def test_master_lines_parse_and_format():
    assert model.parse_master_line("") is None
    assert model.parse_master_line("   # a comment") is None
    assert model.parse_master_line("param-write l1 -1.5e1") == ("l1", -15.0)
    for line, message in [("param-write l1", "expected 'param-write NAME VALUE', got "
                                             "'param-write l1'"),
                          ("param-read l1 1", "expected 'param-write NAME VALUE', got "
                                              "'param-read l1 1'"),
                          ("param-write nosuch 1", "unknown parameter 'nosuch'")]:
        with pytest.raises(ValueError) as exc:
            model.parse_master_line(line)
        assert str(exc.value) == message
    assert model.format_value(-0.0) == "0" and model.format_value(0.1) == "0.1"
    assert model.format_value(1 / 3) == "0.333333333333"
    assert model.master_lines({"k": 100.0, "l2": -4.0}) == ["param-write k 100",
                                                            "param-write l2 -4"]
    assert model.sil_set_options({"k": 100.0, "gamma": 0.1}) == "--set k=100 --set gamma=0.1"
    assert model.select(PAPER, ("k", "ko")) == {"k": 100.0, "ko": 10.0}


def test_paper_and_defaults_are_the_same_object_of_truth():
    assert model.PAPER == Params()
    with pytest.raises(AttributeError, match="no attribute 'NOT_THERE'"):
        model.NOT_THERE                          # noqa: B018
    assert model.find_defaults().name == "epac_defaults.h"
    p = Path(__file__)
    with pytest.raises(BadInput, match="defaults header not found"):
        model.find_defaults(p.with_name("nope.h"))
    assert model.find_defaults(p) == p           # an explicit path is taken as given


# ---------------------------------------------------------------------------
# protocol: ids, nodes, parameter names, encode/decode edges

def test_node_ids_and_frame_ids():
    for ok in (1, 62):
        check_node(ok)
    check_node(BROADCAST_NODE, allow_broadcast=True)
    for bad, allow, message in [(0, False, "node id 0 out of range 1..62"),
                                (63, False, "node id 63 out of range 1..62"),
                                (64, True, "node id 64 out of range 1..63")]:
        with pytest.raises(ProtocolError) as exc:
            check_node(bad, allow_broadcast=allow)
        assert str(exc.value) == message
    assert PROTO.frame_id("Command", 63) == 0x7E0
    assert PROTO.frame_id("CommandBroadcast", 5) == 0x7E0
    assert PROTO.frame_id("Command", 2) == 0x40
    with pytest.raises(ProtocolError, match="node id 63 out of range 1..62"):
        PROTO.frame_id("Heartbeat", 63)
    assert format_id(0x28, False) == "0x028" and format_id(0x28, True) == "0x00000028"


def test_encode_broadcast_strict_ranges_and_decode_edges():
    msg = PROTO.encode("Command", 63, {"Command": 4})
    assert (msg.arbitration_id, msg.is_extended_id, bytes(msg.data)) == (0x7E0, False, b"\x04")
    msg = PROTO.encode("Command", 3, {"Command": 4})
    assert msg.arbitration_id == 0x60 and msg.is_extended_id is False
    with pytest.raises(ProtocolError, match=r"^SetVelocity: cannot encode \{'Vd': 100.0, "):
        PROTO.encode("SetVelocity", 1, {"Vd": 100.0, "VdDot": 0.0})   # DBC range 80 m/s
    good = PROTO.encode("TelemetryA", 4, {"Seq": 1, "V": 0.5, "Vd": 0.25})
    good.timestamp = 12.5
    dec = PROTO.decode(good)
    assert (dec.name, dec.node, dec.timestamp) == ("TelemetryA", 4, 12.5)
    for other in (can.Message(arbitration_id=good.arbitration_id, is_extended_id=True,
                              data=good.data),
                  can.Message(arbitration_id=good.arbitration_id, is_extended_id=False,
                              is_remote_frame=True, dlc=8),
                  can.Message(is_error_frame=True),
                  can.Message(arbitration_id=0x01F, is_extended_id=False, data=b"\x00")):
        assert PROTO.decode(other) is None
    short = can.Message(arbitration_id=0x088, is_extended_id=False, data=b"\x01\x02")
    with pytest.raises(ProtocolError, match=r"^TelemetryA \(id 0x088\): cannot decode 0102: "):
        PROTO.decode(short)


def test_parameter_ids_by_name_and_number():
    assert PROTO.param_id("ko_sign") == 18 and PROTO.param_id(7) == 7
    assert PROTO.param_id("1") == 1 and PROTO.param_id("255") == 255
    assert PROTO.param_id("0x22") == 34
    for text, message in [("0", "parameter id 0 out of range 1..255"),
                          ("256", "parameter id 256 out of range 1..255")]:
        with pytest.raises(ProtocolError) as exc:
            PROTO.param_id(text)
        assert str(exc.value) == message
    with pytest.raises(ProtocolError) as exc:
        PROTO.param_id("sigma9")
    assert str(exc.value) == ("unknown parameter 'sigma9' (known: "
                              + " ".join(PROTO.param_ids) + ")")
    assert PROTO.param_label(2) == "sigma0" and PROTO.param_label(99) == "id 99"
    assert PROTO.state_name(9) == "?9" and PROTO.fault_name(5) == "Config"
    assert PROTO.status_name(4) == "ReadOnly"
    assert PROTO.code_of("Heartbeat", "FaultCode", "Watchdog") == 1
    with pytest.raises(ProtocolError, match=r"Heartbeat.State: no value 'Running'"):
        PROTO.code_of("Heartbeat", "State", "Running")
    with pytest.raises(ProtocolError, match="unknown command 'Reboot'"):
        PROTO.command_code("Reboot")
    assert PROTO.valid_heartbeat({"State": 3, "FaultCode": 5})
    assert PROTO.valid_heartbeat({"State": 4, "FaultCode": 0})      # Stopping
    assert PROTO.valid_heartbeat({"State": 3, "FaultCode": 7})      # TravelLimit
    assert not PROTO.valid_heartbeat({"State": 5, "FaultCode": 0})
    assert not PROTO.valid_heartbeat({"State": 0, "FaultCode": 8})


# ---------------------------------------------------------------------------
# design: the numerical pieces at their edges

def test_strip_leading_zeros_and_hurwitz_tolerance():
    np.testing.assert_array_equal(design.strip_leading_zeros([0.0, 0.0, 2.0, 1.0]), [2.0, 1.0])
    np.testing.assert_array_equal(design.strip_leading_zeros([1e-14, 3.0, 1.0]), [3.0, 1.0])
    np.testing.assert_array_equal(design.strip_leading_zeros([0.0, 0.0]), [0.0])
    np.testing.assert_array_equal(design.strip_leading_zeros([1e-3, 5.0]), [1e-3, 5.0])
    assert design.strip_leading_zeros([]).size == 0
    assert design.strip_leading_zeros([0, 1]).dtype == float
    assert design.is_hurwitz([-1.0, -2 + 1j])
    assert not design.is_hurwitz([-1.0, 0.0]) and not design.is_hurwitz([-1.0, 1e-3])
    assert design.is_hurwitz([-1.5e-12])                     # beyond the tolerance 1e-12
    assert not design.is_hurwitz([-0.5e-12])                 # within it: not clearly stable
    assert design.is_hurwitz([-1.5e-12], scale=0.1)          # the scale is at least 1
    assert not design.is_hurwitz([-1e-9], scale=1e4)         # relative to the scale


def test_conjugate_pairs_and_cancellation():
    assert design._is_conjugate_closed(np.array([-3 + 2j, -3 - 2j]))
    assert design._is_conjugate_closed(np.array([-1.0 + 0j, -2.0 + 0j]))
    assert not design._is_conjugate_closed(np.array([-3 + 2j, -3 + 2j]))
    assert not design._is_conjugate_closed(np.array([-3 + 2j, -4 - 2j]))
    assert design._is_conjugate_closed(np.array([-3 + 2j, -3 - 2j + 1e-10j]))
    assert not design._is_conjugate_closed(np.array([-3 + 2j, -3 - 2j + 1e-8j]))
    assert design._is_conjugate_closed(np.array([-3e6 + 2e6j, -3e6 - 2e6j + 1e-4j]))
    # (s + 10) / ((s + 10)(s + 5)) -> 1 / (s + 5)
    num, den, gone = design.cancel_common_roots(np.array([0.0, 2.0, 20.0]),
                                                np.poly([-10.0, -5.0]))
    np.testing.assert_allclose(num, [2.0])
    np.testing.assert_allclose(den, [1.0, 5.0])
    assert gone == [pytest.approx(-10.0)]
    num, den, gone = design.cancel_common_roots(np.array([1.0, 10.0]),
                                                np.poly([-10.001, -5.0]))
    assert gone == [] and den.size == 3
    num, den, gone = design.cancel_common_roots(np.array([1.0, 1e6 + 0.5]),
                                                np.poly([-1e6, -5.0]))
    assert len(gone) == 1                  # relative to the root: 0.5 in 1e6 cancels


def test_spr_test_fields_on_the_paper():
    num, den = np.array([1.0, 10.0]), np.array([1.0, 15.0, 10.0 / 3.0])
    s = design.spr_frequency_test(num, den)
    assert s.spr and s.hurwitz and s.exact_positive and s.relative_degree == 1
    assert s.re_at_zero == pytest.approx(3.0)
    assert s.w2_re_limit == pytest.approx(15.0 - 10.0)
    assert s.grid_points == design.GRID_POINTS
    poles = np.abs(np.roots(den))
    assert s.grid_w_range == pytest.approx((1e-3 * min(min(poles), 10.0),
                                            1e3 * max(max(poles), 10.0)))
    assert s.grid_min_re > 0
    # relative degree 2 is never SPR; a right-half-plane pole neither
    assert not design.spr_frequency_test(np.array([1.0]), den).spr
    assert math.isnan(design.spr_frequency_test(np.array([1.0]), den).w2_re_limit)
    rhp = design.spr_frequency_test(num, np.array([1.0, -1.0, 2.0]))
    assert not rhp.hurwitz and not rhp.spr
    assert not design.spr_frequency_test(-num, den).spr      # negative gain
    assert math.isnan(design.spr_frequency_test(num, np.array([1.0, 3.0, 0.0])).re_at_zero)


def test_positive_on_the_half_line():
    assert design._positive_on_half_line(np.array([1.0, 0.0, 1.0]))       # x^2 + 1
    assert design._positive_on_half_line(np.array([2.0]))
    assert not design._positive_on_half_line(np.array([-2.0]))
    assert not design._positive_on_half_line(np.array([1.0, 0.0]))        # r(0) = 0
    assert not design._positive_on_half_line(np.array([1.0, -3.0, 2.0]))  # roots 1, 2
    assert design._positive_on_half_line(np.array([1.0, 3.0, 2.0]))       # roots -1, -2
    assert not design._positive_on_half_line(np.array([-1.0, 0.0, 1.0]))  # r(1) = 0


def test_place_errors():
    a, _, _, c = model.state_space(PAPER)
    with pytest.raises(ValueError, match="need 2 poles, got 3"):
        design.place_observer_poles(a, c, [-1, -2, -3])
    with pytest.raises(ValueError, match="poles must be finite"):
        design.place_observer_poles(a, c, [-1, math.nan])
    with pytest.raises(ValueError, match="complex poles must come as a conjugate pair"):
        design.place_observer_poles(a, c, [-1 + 1j, -2])
    with pytest.raises(ValueError, match=r"\(c, A\) is not observable"):
        design.place_observer_poles(a, np.array([[0.0, 1.0]]) * 0, [-1, -2])
    l_gain = design.place_observer_poles(a, c, [-10.0, -5.0])
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(a - l_gain @ c)), [-10.0, -5.0])
    assert design.observability_rank(np.array([[0.0, 0.0], [0.0, 2.0]])) == 1


def test_analysis_json_and_checks():
    res = design.analyse(PAPER)
    doc = res.as_dict()
    assert set(doc) >= {"params", "vmax_m_per_s", "placed_poles", "A", "b", "c", "L",
                        "observability_matrix", "observability_rank", "A_minus_Lc",
                        "observer_poles", "G_o", "spr", "kyp", "inequalities",
                        "ko_injection", "checks"}
    assert doc["b"] == [1.0, -1.0] and doc["c"] == [1.0, 0.0] and doc["L"] == [13.96, 0.6667]
    assert doc["observability_rank"] == 2 and doc["placed_poles"] is None
    assert doc["G_o"]["num"] == pytest.approx([1.0, 10.0])
    assert doc["G_o"]["zeros"] == [[pytest.approx(-10.0), 0.0]]
    assert doc["G_o"]["cancelled_roots"] == []
    assert doc["kyp"]["found"] is True and doc["spr"]["spr"] is True
    assert res.all_pass() and not res.all_pass(strict=True)
    strong = design.analyse(PAPER.replace(ko=5000.0, k=20000.0))
    assert strong.all_pass(strict=True)
    placed = design.analyse(design.place(PAPER, [-10.0, -5.0]), placed=[-10.0, -5.0])
    assert placed.as_dict()["placed_poles"] == [[-10.0, 0.0], [-5.0, 0.0]]


# ---------------------------------------------------------------------------
# epac-gains: the report's lines (the README's figures) and its formats
#
# The report's figures are computed here, with numpy, from the formulas
# epac-gains documents (its --help, docs/model.md), never with
# epac_tools.design, and compared with the figures the report prints:
#
#   A = [[-(sigma1+sigma2)/m, -sigma0/m], [1, 0]], b = (sigma1/m, -1), c = (1, 0),
#   L = (l1, l2), F = A - L c, its poles eig(F);
#   G_o(s) = c adj(sI - F) b / det(sI - F): for 2 states, F = [[f11, f12],
#     [f21, f22]] and b = (b1, b2),
#     num = b1 s + (f12 b2 - f22 b1), den = s^2 - tr(F) s + det(F);
#   with num = n1 s + n0, den = s^2 + d1 s + d0:
#     Re G_o(jw) |den(jw)|^2 = R(w^2), R(x) = n0 d0 + (n1 d1 - n0) x,
#     w^2 Re G_o(jw) -> n1 d1 - n0;
#   KY lemma, eq. (15): P = P^T with P b = c^T leaves one free t = p12
#     (p11 = (1 - t b2)/b1, p22 = -t b1/b2); Q(t) = -(P F + F^T P) is affine
#     in t, lambda_min(Q(t)) = a(t) - sqrt(d(t)^2 + o(t)^2) with a, d, o the
#     affine mean, half difference and off-diagonal of Q; its maximum in
#     closed form (below) is lambda_m;
#   the inequalities k_o > (sigma0 V_M/f_m)^2/(0.5 lambda_m) and
#     k > (sigma1 sigma0 V_M/(m f_m) + sigma0/m)^2/(0.25 lambda_m);
#   the k_o injection of eq. (14): eig(F - s k_o b c), s = +1 and -1.
#
# Tolerance: the report prints its figures with 6 significant digits (%.6g,
# the matrices %11.6g), so a printed figure is within half a unit of its 6th
# digit, at most 5e-6 of its value. The tool's arithmetic and this file's
# (eigenvalues, polynomials, its golden section on t against the closed form
# here: it stops at |dt| ~ 1e-13, and at the maximum lambda_min is flat to
# second order) differ by ~1e-12 relative, nothing next to that. So each
# printed figure must be within PRINTED_REL of the value computed here, and
# a zero entry within ZERO_ABS times the matrix's largest: a figure of the
# tool's wrong by more than the print rounding fails.
PRINTED_REL = 5e-6 + 1e-9
ZERO_ABS = 1e-9
UNSIGNED = r"(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?"
NUMBER = r"[-+]?" + UNSIGNED


def _by_hand(p, vmax=10.0):
    """Every figure of the report for Params p, computed here."""
    a_mat = np.array([[-(p.sigma1 + p.sigma2) / p.m, -p.sigma0 / p.m], [1.0, 0.0]])
    b = np.array([p.sigma1 / p.m, -1.0])
    c = np.array([1.0, 0.0])
    f = a_mat - np.outer([p.l1, p.l2], c)
    poles = np.linalg.eigvals(f)
    num = np.array([b[0], f[0, 1] * b[1] - f[1, 1] * b[0]])
    den = np.array([1.0, -np.trace(f), np.linalg.det(f)])
    (n1, n0), d1, d0 = num, den[1], den[2]
    # R(x) = n0 d0 + (n1 d1 - n0) x is linear: > 0 on x >= 0 iff R(0) > 0 and
    # its slope >= 0
    exact_positive = bool(n0 * d0 > 0.0 and n1 * d1 - n0 >= 0.0)
    w2_limit = n1 * d1 - n0

    def re_g(w):
        """Re G_o(jw) = R(w^2) / |den(jw)|^2."""
        return (n0 * d0 + (n1 * d1 - n0) * w * w) / ((d0 - w * w) ** 2 + (d1 * w) ** 2)
    # the KY family P(t) = P0 + t N and Q(t) = Q0 + t Q1
    p0 = np.array([[1.0 / b[0], 0.0], [0.0, 0.0]])
    n_dir = np.array([[-b[1] / b[0], 1.0], [1.0, -b[0] / b[1]]])
    q0, q1 = -(p0 @ f + f.T @ p0), -(n_dir @ f + f.T @ n_dir)
    a0, a1 = np.trace(q0) / 2.0, np.trace(q1) / 2.0
    h0, h1 = (q0[0, 0] - q0[1, 1]) / 2.0, (q1[0, 0] - q1[1, 1]) / 2.0
    o0, o1 = q0[0, 1], q1[0, 1]
    # lambda_min(Q(t)) = a0 + a1 t - sqrt(S u^2 + C) with u = t + K/S,
    # S = h1^2 + o1^2, K = h0 h1 + o0 o1, C = h0^2 + o0^2 - K^2/S >= 0.
    # With S > a1^2 the derivative a1 - S u / sqrt(S u^2 + C) is zero at
    # u = a1 sqrt(C / (S (S - a1^2))): the maximum, attained. With S = a1^2 it
    # rises towards a0 - a1 K/S as u -> sign(a1) inf (not attained).
    s_, k_ = h1 * h1 + o1 * o1, h0 * h1 + o0 * o1
    c_ = max(h0 * h0 + o0 * o0 - k_ * k_ / s_, 0.0)
    attained = s_ > a1 * a1 * (1.0 + 1e-12)
    if attained:
        t = -k_ / s_ + a1 * math.sqrt(c_ / (s_ * (s_ - a1 * a1)))
        lam_m = a0 + a1 * t - math.sqrt(s_ * (t + k_ / s_) ** 2 + c_)
    else:
        t = math.nan
        lam_m = a0 - a1 * k_ / s_                       # the supremum
    p_mat, q_mat = p0 + t * n_dir, q0 + t * q1
    lam_p = float(np.min(np.linalg.eigvalsh(p_mat))) if attained else math.nan
    hurwitz = bool(np.all(poles.real < 0.0))
    ko_num = (p.sigma0 * vmax / p.fc) ** 2
    k_num = (p.sigma1 * p.sigma0 * vmax / (p.m * p.fc) + p.sigma0 / p.m) ** 2
    ko_bound = ko_num / (0.5 * lam_m) if lam_m > 0.0 else math.inf
    k_bound = k_num / (0.25 * lam_m) if lam_m > 0.0 else math.inf
    injection = {sign: np.linalg.eigvals(f - sign * p.ko * np.outer(b, c))
                 for sign in (1.0, -1.0)}
    # a certificate needs P > 0 too; without a finite maximiser (the
    # supremum) Q > 0 with F Hurwitz forces P > 0 (Lyapunov)
    kyp_found = bool(lam_m > 0.0 and (lam_p > 0.0 if attained else hurwitz))
    return {
        "A": a_mat, "b": b, "c": c, "F": f, "poles": poles, "hurwitz": hurwitz,
        "obs_rank": int(np.linalg.matrix_rank(np.vstack([c, c @ a_mat]))),
        "num": num, "den": den, "zeros": np.roots(num), "exact_positive": exact_positive,
        "w2_limit": w2_limit, "re_g": re_g,
        "spr": bool(hurwitz and n1 > 0.0 and exact_positive and w2_limit > 0.0),
        "P": p_mat, "Q": q_mat, "lambda_p": lam_p, "lambda_m": lam_m, "attained": attained,
        "kyp": kyp_found, "ko_num": ko_num, "k_num": k_num,
        "ko_bound": ko_bound, "k_bound": k_bound,
        "ko_met": p.ko > ko_bound, "k_met": p.k > k_bound, "injection": injection,
    }


def _numbers(text):
    return [float(x) for x in re.findall(NUMBER, text)]


def _line(lines, pattern):
    """The groups of the one report line that matches pattern (all of it)."""
    found = [m for m in (re.fullmatch(pattern, ln) for ln in lines) if m]
    assert len(found) == 1, (pattern, lines)
    return found[0].groups()


def _matrix_after(lines, header):
    i = lines.index(header)
    return np.array([_numbers(lines[i + 1]), _numbers(lines[i + 2])])


def _poly_coeffs(text):
    """'s^2 + 15 s + 3.333' -> [1, 15, 3.333] (the report's polynomials: terms
    joined by ' + ' or ' - ', a leading '-' on the first)."""
    parts = re.split(r" ([-+]) ", text.strip())
    coeffs = {}
    for sign, term in zip(["+", *parts[1::2]], parts[0::2]):
        m = re.fullmatch(rf"(-)?({UNSIGNED})?\s*(s)?(?:\^(\d+))?", term)
        assert m and (m.group(2) or m.group(3)), (term, text)
        value = float(m.group(2)) if m.group(2) else 1.0
        negative = (sign == "-") != bool(m.group(1))
        deg = int(m.group(4)) if m.group(4) else (1 if m.group(3) else 0)
        coeffs[deg] = -value if negative else value
    return [coeffs.get(d, 0.0) for d in range(max(coeffs), -1, -1)]


def _complexes(text):
    return sorted((complex(z.strip()) for z in text.split(",")),
                  key=lambda z: (z.real, z.imag))


def _close(printed, expected, what):
    """printed (parsed from the report) is expected (computed here) within
    the print rounding; an infinite figure (no bound) must be printed inf."""
    printed, expected = np.asarray(printed, dtype=complex), np.asarray(expected, dtype=complex)
    assert printed.shape == expected.shape, (what, printed, expected)
    finite = np.isfinite(expected)
    assert np.all(printed[~finite] == expected[~finite]), (what, printed, expected)
    got, want = printed[finite], expected[finite]
    scale = float(np.max(np.abs(want), initial=0.0)) or 1.0
    ok = np.abs(got - want) <= PRINTED_REL * np.abs(want) + ZERO_ABS * scale
    assert np.all(ok), f"{what}: printed {printed.tolist()}, computed here {expected.tolist()}"


def _check_report(text, p, strict=False):
    """Every figure of the report for p against _by_hand; returns its figures."""
    want = _by_hand(p)
    lines = text.splitlines()

    def yes(flag):
        return "yes" if flag else "NO"

    _close(_matrix_after(lines, "  A ="), want["A"], "A")
    b_txt, c_txt = _line(lines, r"  b = \((.*)\)\^T   c = \((.*)\)")
    _close(_numbers(b_txt), want["b"], "b")
    _close(_numbers(c_txt), want["c"], "c")
    assert f"[1] (c, A) observable: {yes(want['obs_rank'] == 2)} " \
           f"(rank [c; cA] = {want['obs_rank']})" in lines
    assert f"[2] A - L c Hurwitz: {yes(want['hurwitz'])}" in lines
    _close(_matrix_after(lines, "  A - L c ="), want["F"], "A - L c")
    (poles,) = _line(lines, r"  poles: (.*)  \[1/s\]")
    _close(_complexes(poles), sorted(want["poles"], key=lambda z: (z.real, z.imag)), "poles")
    assert "[3] G_o(s) = c (sI - A + Lc)^-1 b strictly positive real: " \
           f"{yes(want['spr'])}" in lines
    num, den = _line(lines, r"  G_o\(s\) = \((.*)\) / \((.*)\)")
    _close(_poly_coeffs(num), want["num"], "G_o numerator")
    _close(_poly_coeffs(den), want["den"], "G_o denominator")
    (zeros,) = _line(lines, r"  zeros: (.*)")
    _close(_complexes(zeros), want["zeros"], "zeros")
    assert f"  relative degree 1; denominator Hurwitz: {yes(want['hurwitz'])}" in lines
    re0, re_min, w_min = _line(lines, rf"  Re G_o\(j0\) = ({NUMBER}); min Re G_o\(jw\) on \d+ log "
                                      rf"points, w in \[.*\] rad/s: ({NUMBER}) at w = ({NUMBER})")
    _close([float(re0)], [want["num"][1] / want["den"][2]], "Re G_o(j0)")
    # the grid's minimum is Re G_o at the printed w; that w is rounded too, and
    # moves Re G_o by its relative error times |d ln Re G_o / d ln w| (2 at most
    # past the last corner), hence the wider tolerance
    w = float(w_min)
    re_at = [want["re_g"](w * (1.0 - 1e-6)), want["re_g"](w), want["re_g"](w * (1.0 + 1e-6))]
    slope = abs(re_at[2] - re_at[0]) / (2e-6 * abs(re_at[1]))
    assert abs(float(re_min) - re_at[1]) <= PRINTED_REL * (1.0 + slope) * abs(re_at[1]), \
        (re_min, w_min, re_at[1])
    assert "  Re G_o(jw) > 0 for all w (exact, roots in w^2): " \
           f"{yes(want['exact_positive'])}" in lines
    (limit,) = _line(lines, rf"  lim w\^2 Re G_o\(jw\) \(w -> inf\) = ({NUMBER})(?:  \(must be > 0\))?")
    _close([float(limit)], [want["w2_limit"]], "lim w^2 Re G_o")
    assert f"[4] KY lemma certificate, eq. (15): {yes(want['kyp'])}" in lines
    lam_p, lam_m = _line(lines, rf"  lambda_min\(P\) = ({NUMBER}), lambda_m = lambda_min\(Q\) "
                                rf"= ({NUMBER}), \|P b - c\^T\| = {NUMBER}")
    if want["attained"]:
        _close(_matrix_after(lines, "  P ="), want["P"], "P")
        _close(_matrix_after(lines, "  Q = -(P (A - Lc) + (A - Lc)^T P) ="), want["Q"], "Q")
        _close([float(lam_p), float(lam_m)], [want["lambda_p"], want["lambda_m"]],
               "lambda_min(P), lambda_m")
    else:
        # only a supremum: the tool stops within its 1e-3 (relative) of it
        assert want["lambda_m"] * (1.0 - 1e-3) <= float(lam_m) <= want["lambda_m"]
    (vmax, lam_again) = _line(
        lines, rf"sufficient inequalities at V_M = ({NUMBER}) m/s \(lambda_m = ({NUMBER})\)"
               + (":" if strict else ", informational:"))
    assert float(vmax) == 10.0 and lam_again == lam_m

    def met(flag):
        return "met" if flag else "not met"
    ko = _line(lines, rf"  k_o > \(sigma0 V_M/f_m\)\^2 / \(0\.5 lambda_m\) = ({NUMBER}) / "
                      rf"({NUMBER}) = ({NUMBER}|inf); k_o = {p.ko:g}: (met|not met)")
    k = _line(lines, r"  k > \(sigma1 sigma0 V_M/\(m f_m\) \+ sigma0/m\)\^2 / \(0\.25 lambda_m\) "
                     rf"= ({NUMBER}) / ({NUMBER}) = ({NUMBER}|inf); k = {p.k:g} 1/s: (met|not met)")
    if want["attained"]:
        _close([float(x) for x in ko[:3]],
               [want["ko_num"], 0.5 * want["lambda_m"], want["ko_bound"]], "k_o inequality")
        _close([float(x) for x in k[:3]],
               [want["k_num"], 0.25 * want["lambda_m"], want["k_bound"]], "k inequality")
    assert (ko[3], k[3]) == (met(want["ko_met"]), met(want["k_met"]))
    for sign, label in ((1.0, r"s = \+1 \(error eq\. and Lyapunov; default\)"),
                        (-1.0, r"s = -1 \(eq\. \(14\) as printed\)")):
        eig, verdict = _line(lines, rf"  {label}: eigenvalues (.*) \[1/s\]: (Hurwitz|NOT Hurwitz.*)")
        expected = sorted(want["injection"][sign], key=lambda z: (z.real, z.imag))
        _close(_complexes(eig), expected, f"injection s = {sign:+g}")
        assert verdict.startswith("Hurwitz" if all(z.real < 0 for z in expected) else "NOT")
    failed = [name for name, ok in (("observable", want["obs_rank"] == 2),
                                    ("observer_hurwitz", want["hurwitz"]),
                                    ("spr_frequency", want["spr"]),
                                    ("kyp_certificate", want["kyp"])) if not ok]
    if strict:
        failed += [name for name, ok in (("ko_inequality", want["ko_met"]),
                                         ("k_inequality", want["k_met"])) if not ok]
    assert lines[-1] == ("verdict: FAIL (" + ", ".join(failed) + ")" if failed
                         else "verdict: PASS")
    return want


def test_report_lines_of_the_paper():
    text = gains.format_report(design.analyse(PAPER))
    lines = set(text.splitlines())
    # the parameters as given (inputs, not figures)
    for line in [
        "  plant  m=10 kg  sigma0=100 N/m  sigma1=10 N*s/m  sigma2=0.4 N*s/m",
        "         f_m=50 N  f_M=200 N  v_s=0.001 m/s  k_ba=0.7169",
        "  gains  l1=13.96 1/s  l2=0.6667  k=100 1/s  k_o=10  gamma=0.1",
    ]:
        assert line in lines, line
    assert text.startswith("epac-gains: observer and controller gain check (paper, "
                           "section 3)\n\nparameters (SI):\n")
    want = _check_report(text, PAPER)
    # the paper's gains pass every check and meet neither sufficient inequality
    assert want["spr"] and want["kyp"] and want["attained"]
    assert not want["ko_met"] and not want["k_met"]
    assert not all(z.real < 0 for z in want["injection"][-1.0])
    assert "verdict: PASS" in lines
    strict = gains.format_report(design.analyse(PAPER), strict=True)
    _check_report(strict, PAPER, strict=True)
    assert "verdict: FAIL (ko_inequality, k_inequality)" in strict
    # placed L: F's characteristic polynomial s^2 + (1.04 + l1) s + 10 (1 - l2)
    # is (s + 3)^2 + 4, so l1 = 4.96 1/s and l2 = -0.3
    placed_params = design.place(PAPER, [-3 + 2j, -3 - 2j])
    assert (placed_params.l1, placed_params.l2) == (pytest.approx(4.96), pytest.approx(-0.3))
    placed = gains.format_report(design.analyse(placed_params, placed=[-3 + 2j, -3 - 2j]))
    assert "  L placed for observer poles: -3+2j, -3-2j" in placed
    want = _check_report(placed, placed_params)
    assert not want["spr"] and not want["kyp"]
    assert "verdict: FAIL (spr_frequency, kyp_certificate)" in placed
    # an observer pole on the zero -sigma0/sigma1 = -10: (s + 10)/((s + 10)(s + 5))
    zero_params = design.place(PAPER, [-10.0, -5.0])
    zero = gains.format_report(design.analyse(zero_params))
    want = _check_report(zero, zero_params)
    assert not want["attained"]     # lambda_min(Q) only tends to its supremum
    cancelled, min_num, min_den = _line(
        zero.splitlines(), r"  pole-zero cancellation at (.*): minimal G_o\(s\) = \((.*)\) / \((.*)\)")
    common = [z for z in want["zeros"] if np.min(np.abs(np.roots(want["den"]) - z)) < 1e-9]
    _close(_complexes(cancelled), common, "cancelled root")
    others = [r for r in np.roots(want["den"]) if np.min(np.abs(np.asarray(common) - r)) > 1e-9]
    _close(_poly_coeffs(min_num), [want["num"][0]], "minimal numerator")
    _close(_poly_coeffs(min_den), np.real(np.poly(others)), "minimal denominator")


def test_small_formats():
    assert gains._poly([1.0, 15.0, 3.3333]) == "s^2 + 15 s + 3.3333"
    assert gains._poly([0.0, 1.0, 10.0]) == "s + 10"
    assert gains._poly([-2.0, 0.0, -1.0]) == "-2 s^2 - 1"
    assert gains._poly([2.0, 1.0]) == "2 s + 1" and gains._poly([1.0]) == "1"
    assert gains._poly([0.0]) == "0" and gains._poly([-1.0, 1.0], var="x") == "-x + 1"
    assert gains._cplx(-3 + 2j) == "-3+2j" and gains._cplx(-3 - 2j) == "-3-2j"
    assert gains._cplx(-5 + 1e-14j) == "-5" and gains._cplx(1 / 3, digits=3) == "0.333"
    assert gains._yes(True) == "yes" and gains._yes(False) == "NO"
    assert gains._matrix(np.array([[1.0, -2.5]])) == "    [          1,        -2.5]"
    assert cli.json_safe({"a": [math.inf, 1.0, (math.nan,)]}) == \
        {"a": [None, 1.0, [None]]}
    assert gains.emit_text(PAPER, "master") == ("param-write l1 13.96\nparam-write l2 0.6667\n"
                                                "param-write k 100\nparam-write ko 10\n"
                                                "param-write gamma 0.1\n")
    assert gains.emit_text(PAPER, "sil", include_all=True).startswith("--set m=10 --set sigma0=100")
    with pytest.raises(ValueError, match="unknown emit format 'xml'"):
        gains.emit_text(PAPER, "xml")


@pytest.mark.parametrize("text, message", [
    ("what", "--place: not a number: 'what' (use e.g. -5, -3+2j or zero)"),
    ("nanj", "--place: pole must be finite, got 'nanj'"),
    ("1e999", "--place: pole must be finite, got '1e999'"),
    ("inf", "--place: not a number: 'inf' (use e.g. -5, -3+2j or zero)"),
])
def test_pole_parse_messages(text, message):
    with pytest.raises(BadInput) as exc:
        gains.parse_pole(text, PAPER)
    assert str(exc.value) == message


def test_poles_by_word_and_by_i():
    assert gains.parse_pole(" Zero ", PAPER) == complex(-10.0)
    assert gains.parse_pole("-3+2i", PAPER) == complex(-3, 2)
    with pytest.raises(BadInput, match="G_o has no finite zero when sigma1 = 0"):
        gains.parse_pole("zero", PAPER.replace(sigma1=0.0))


def test_gains_help_lists_every_parameter_with_unit_and_default(capsys):
    assert gains.run(["--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    for text in ["--m VALUE moving mass [kg] (default 10)",
                 "--fc VALUE, --fm VALUE Coulomb friction level [N] (default 50)",
                 "--fs VALUE, --fM VALUE static (break-away) friction level [N] (default 200)",
                 "[dimensionless] (default 0.7169)", "(default 0.001)",
                 "plant/model parameters and gains (SI units; default: the paper's)"]:
        assert text in out, text
    # the paper's symbols as aliases
    assert gains.run(["--fm", "60", "--json", "-"]) in (0, 1)
    import json
    assert json.loads(capsys.readouterr().out)["params"]["fc"] == 60.0
    assert gains.run(["--fM", "40"]) == 2
    assert "fs (static friction, 40.0 N) must be >= fc" in capsys.readouterr().err
