"""FMI 2.0 co-simulation export: a scenario's vessel or controller as an FMU.

``shipdp export-fmu SCENARIO --part vessel|controller --out FILE.fmu`` is
:func:`shipdp.commands.export_fmu.export_fmu`; :func:`build_fmu` builds. The FMUs are built
with pythonfmu (``pip install 'shipdp[fmi]'``); they run in a Python that has shipdp (and pythonfmu)
installed, which is where the FMU's binary finds its model. The scenario is
embedded as a resource (``resources/scenario.toml``), so the FMU is the
scenario's plant or controller, not a general one.

Variables (all ``Real``, SI):

* vessel: inputs ``tau_x``, ``tau_y``, ``tau_psi`` (commanded body-frame
  force, N, N, N m, held over the step); outputs ``x``, ``y``, ``psi``,
  ``u``, ``v``, ``r`` (true pose, m, m, rad, and body velocity, m/s, m/s,
  rad/s) and ``x_meas`` ... ``r_meas`` (what a controller is told: the
  observer's estimate, or the true state without a sensor);
* controller: inputs ``x_meas`` ... ``r_meas``; outputs ``tau_x``,
  ``tau_y``, ``tau_psi``, a direct function of the inputs at the same
  instant (the sampled-data loop of ``simulate``).

The communication step must be a whole number of the scenario's
``controller_period``. See ``docs/fmi.md`` for connecting them to other FMUs.

An FMU is reproducible: the same scenario, part and controller give the same
bytes (with the same shipdp and pythonfmu). Its ``guid`` is derived from what
it contains (a name-based UUID, RFC 4122 version 5), its optional
``generationDateAndTime`` is left out (FMI 2.0, section 2.2.1), and its zip
entries carry one fixed time stamp and mode.
"""

from __future__ import annotations

import hashlib
import re
import shutil
import tempfile
import uuid
import zipfile
from pathlib import Path

from ..errors import BadInputError

__all__ = ["PARTS", "build_fmu"]

#: The parts an FMU can be made of, and the model (class) name of each.
PARTS = {"vessel": "ShipdpVessel", "controller": "ShipdpController"}
_SCRIPTS = {"vessel": "_vessel_slave.py", "controller": "_controller_slave.py"}


def build_fmu(sc, part: str, dest: Path, *, controller: str | None = None) -> Path:
    """Build an FMI 2.0 co-simulation FMU of the validated scenario ``sc``'s ``part`` at ``dest`` (atomically).

    ``controller``: which controller of the scenario (its plant, for the vessel); default the first.
    The command, with its checks of the output and the scenario, is
    :func:`shipdp.commands.export_fmu.export_fmu`.

    Raises
    ------
    BadInputError
        pythonfmu is missing; nothing is written.
    """
    from ..config.scenario import scenario_toml
    from ..io.files import atomic_path

    try:
        from pythonfmu import FmuBuilder
    except ImportError:
        raise BadInputError("export-fmu needs the optional extra: pip install 'shipdp[fmi]'") from None
    with tempfile.TemporaryDirectory(prefix="shipdp-fmu-") as tmp:
        t = Path(tmp)
        (t / "scenario.toml").write_text(scenario_toml(sc), encoding="utf-8")
        (t / "controller.txt").write_text(controller or "", encoding="utf-8")
        script = t / _SCRIPTS[part]
        shutil.copyfile(Path(__file__).with_name(_SCRIPTS[part]), script)
        built = FmuBuilder.build_FMU(script, dest=t / "build", project_files=[t / "scenario.toml",
                                                                             t / "controller.txt"])
        with atomic_path(dest) as target:
            _repack(Path(built), Path(target))
    return dest


#: The time stamp of every zip entry of an FMU (the earliest a zip can hold), so that builds are reproducible.
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


def _repack(built: Path, target: Path) -> None:
    """Copy the FMU zip ``built`` to ``target`` reproducibly (module docstring): the entries in name order with
    one time stamp and mode, the model description's ``guid`` from the content, no generation time."""
    with zipfile.ZipFile(built) as src:
        entries = {name: src.read(name) for name in sorted(src.namelist()) if not name.endswith("/")}
    md = entries["modelDescription.xml"].decode("utf-8")
    md = re.sub(r'\s+generationDateAndTime="[^"]*"', "", md)
    digest = hashlib.sha256()
    for name, data in entries.items():
        if name != "modelDescription.xml":
            digest.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    digest.update(re.sub(r'guid="[^"]*"', "", md).encode())
    guid = uuid.uuid5(uuid.NAMESPACE_URL, "urn:shipdp:fmu:" + digest.hexdigest())
    entries["modelDescription.xml"] = re.sub(r'guid="[^"]*"', f'guid="{guid}"', md, count=1).encode("utf-8")
    with zipfile.ZipFile(target, "w") as out:
        for name, data in entries.items():
            info = zipfile.ZipInfo(name, date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.startswith("binaries/") else 0o644) << 16
            out.writestr(info, data)


def __getattr__(name: str) -> object:  # a name that moved to shipdp.commands: warns, for one release
    from .._compat import moved_name
    return moved_name(__name__, name)
