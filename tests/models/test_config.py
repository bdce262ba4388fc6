"""The model configuration: immutable, printable, serializable, validated."""
import dataclasses

import pytest

from shooting.errors import InputError
from shooting.models.config import ModelConfig


def test_immutable():
    cfg = ModelConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.isp_s = 1720.0
    assert cfg.replace(isp_s=1720.0).isp_s == 1720.0 and cfg.isp_s == 1680.0


def test_printable_and_round_trip():
    cfg = ModelConfig(gravity="constant", isp_s=1720.0)
    text = str(cfg)
    for key in ("isp_s", "gravity", "R0_m", "speed_of_sound", "mach_equation", "thrust_prefactor",
                "geopotential", "vehicle.wing_area_m2", "vehicle.mass0_kg"):
        assert key in text
    assert "1720" in text and "constant" in text
    assert ModelConfig.from_dict(cfg.as_dict()) == cfg


@pytest.mark.parametrize("kw,field", [({"gravity": "flat"}, "gravity"), ({"isp_s": -1.0}, "isp_s"),
                                      ({"mach_equation": "x"}, "mach_equation"), ({"R0_m": 0.0}, "R0_m")])
def test_validation(kw, field):
    with pytest.raises(InputError, match=field):
        ModelConfig(**kw)


def test_from_dict_unknown_key():
    with pytest.raises(InputError, match="unknown option"):
        ModelConfig.from_dict({"warp_drive": True})
