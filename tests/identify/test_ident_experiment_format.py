"""The experiment format: free column order and quoted names accepted; every bad-data case one line, nothing written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main
from cosim.identify.experiment import ExperimentError, read_experiment

HEADER = ("time", "u_main", "u_tail", "phi_m", "psi_m")


def columns(samples: int = 300, period: float = 0.01) -> dict[str, np.ndarray]:
    t = np.arange(samples) * period
    return {"time": t, "u_main": np.where(t > 1.0, 0.3, 0.0), "u_tail": np.where((t > 1.5) & (t < 2.0), 0.2, 0.0),
            "phi_m": 0.1 * np.sin(t), "psi_m": -0.49 + 0.2 * np.sin(0.5 * t)}


def write(path: Path, data: dict[str, np.ndarray], names: list[str] | None = None, quote: bool = False) -> Path:
    names = list(data) if names is None else names
    lines = [",".join(f'"{n}"' if quote else n for n in names)]
    lines += [",".join(repr(float(data[n][k])) for n in names) for k in range(len(data[names[0]]))]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_any_column_order_quoted_names_and_extra_columns_read_the_same(tmp_path: Path) -> None:
    data = columns()
    plain = read_experiment(write(tmp_path / "a.csv", data))
    data["extra"] = np.ones(300)
    data["omega_main"] = np.full(300, 1500.0)
    shuffled = read_experiment(write(tmp_path / "b.csv", data, ["psi_m", "extra", "u_tail", "time", "omega_main",
                                                                 "phi_m", "u_main"], quote=True))
    for name in HEADER:
        assert np.array_equal(plain.columns[name], shuffled.columns[name])
    assert shuffled.speeds == ("omega_main",) and "extra" not in shuffled.columns
    assert plain.period == pytest.approx(0.01)


def _bad(data: dict[str, np.ndarray], name: str, index: int, value: float) -> dict[str, np.ndarray]:
    changed = {k: v.copy() for k, v in data.items()}
    changed[name][index] = value
    return changed


BAD = {
    "missing column": (lambda d: {k: v for k, v in d.items() if k != "psi_m"}, "missing column 'psi_m'"),
    "NaN": (lambda d: _bad(d, "phi_m", 42, np.nan), "column 'phi_m' holds nan at data row 43"),
    "infinity": (lambda d: _bad(d, "u_main", 7, np.inf), "column 'u_main' holds inf"),
    "time not increasing": (lambda d: _bad(d, "time", 100, d["time"][99]), "time does not increase at data row 101"),
    "period varies by more than 1 %": (lambda d: _bad(d, "time", 150, d["time"][150] + 0.0002),
                                       "the sample period varies by more than 1%"),
    "period beyond 20 ms": (lambda d: {**d, "time": d["time"] * 3.0}, "the sample period is 30 ms, outside"),
    "period below 1 ms": (lambda d: {**d, "time": d["time"] / 20.0}, "the sample period is 0.5 ms, outside"),
    "PWM above 1": (lambda d: _bad(d, "u_tail", 10, 1.2), "column 'u_tail' is 1.2 at data row 11, outside the PWM"),
    "PWM below -1": (lambda d: _bad(d, "u_main", 12, -1.01), "column 'u_main' is -1.01 at data row 13"),
    "too few samples": (lambda d: {k: v[:50] for k, v in d.items()}, "too few samples: 50 (at least 200)"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_each_bad_data_case_is_one_line_naming_it(tmp_path: Path, case: str) -> None:
    change, message = BAD[case]
    path = write(tmp_path / "bad.csv", change(columns()))
    with pytest.raises(ExperimentError) as raised:
        read_experiment(path)
    assert message in str(raised.value) and "\n" not in str(raised.value)


def test_text_where_a_number_belongs_a_repeated_column_and_an_empty_file_are_named(tmp_path: Path) -> None:
    path = write(tmp_path / "text.csv", columns())
    lines = path.read_text().splitlines()
    lines[5] = lines[5].replace(lines[5].split(",")[3], "abc")
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ExperimentError, match=r"data row 5, column 'phi_m': 'abc' is not a number"):
        read_experiment(path)
    repeated = tmp_path / "repeated.csv"
    repeated.write_text("time,u_main,u_tail,phi_m,psi_m,phi_m\n")
    with pytest.raises(ExperimentError, match="column 'phi_m' appears 2 times"):
        read_experiment(repeated)
    (tmp_path / "empty.csv").write_text("")
    with pytest.raises(ExperimentError, match="empty file"):
        read_experiment(tmp_path / "empty.csv")


@pytest.mark.parametrize("case", ["NaN", "missing column", "period varies by more than 1 %"])
def test_identify_refuses_bad_data_in_one_line_and_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture,
                                                                 case: str) -> None:
    change, message = BAD[case]
    path = write(tmp_path / "bad.csv", change(columns()))
    out = tmp_path / "fit"
    assert main(["identify", str(path), "--out", str(out)]) == 1
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and message in error and error.startswith("tras-cosim: error: bad.csv: ")
    assert not out.exists()


def test_a_parameter_the_plant_does_not_have_is_one_line_and_nothing_is_written(
        tmp_path: Path, plant_fmu: Path, capsys: pytest.CaptureFixture) -> None:
    path = write(tmp_path / "ok.csv", columns())
    out = tmp_path / "fit"
    for params, message in (("c_phi,c_pssi", "the plant has no parameter 'c_pssi'; did you mean 'c_psi'"),
                            ("encoder_counts", "'encoder_counts' is an Integer, not a Real"),
                            ("c_phi,c_phi", "'c_phi' is named twice"), ("c_phi,", "an empty name")):
        assert main(["identify", str(path), "--params", params, "--out", str(out),
                     "--fmu-dir", str(plant_fmu.parent)]) == 1
        error = capsys.readouterr().err
        assert error.count("\n") == 1 and message in error, error
        assert not out.exists()
