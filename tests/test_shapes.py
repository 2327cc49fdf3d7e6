"""Shapes (issue 33): one module per shape family behind one interface, registered by the config's shape name;
every built-in case builds the same particles as before the shapes refactor."""

from __future__ import annotations

import inspect
import json
import typing
from pathlib import Path

import pytest

import floodsph
from floodsph.case.shapes import FLUID_SHAPES, WALL_SHAPES, FluidShape, Lattice, WallShape, fluid_shapes, wall_shapes
from floodsph.case.shapes.base import register_wall
from floodsph.config import schema
from floodsph.config.errors import CaseConfigError
from floodsph.config.load import load_case_config

from shape_fingerprints import DATA, build_names, config_of, fingerprint, refusal_message, refusals

RECORDED = json.loads(DATA.read_text(encoding="utf-8"))


def test_the_recorded_fingerprints_cover_every_built_in_and_extra_case():
    assert sorted(RECORDED["builds"]) == sorted(build_names())
    assert sorted(RECORDED["refusals"]) == sorted(refusals())


@pytest.mark.parametrize("name", sorted(RECORDED["builds"]))
def test_every_builtin_case_builds_bit_identical_particles_after_the_shapes_refactor(name):
    got, want = fingerprint(config_of(name)), RECORDED["builds"][name]
    differ = sorted(k for k in set(got) | set(want) if got.get(k) != want.get(k))
    assert not differ, f"{name}: {differ} differ from tests/data/shape_fingerprints.json"


@pytest.mark.parametrize("name", sorted(RECORDED["refusals"]))
def test_the_geometry_checks_refuse_the_same_cases_with_the_same_messages_after_the_shapes_refactor(name):
    assert refusal_message(refusals()[name]) == RECORDED["refusals"][name]


def _schema_shape_names(union) -> set[str]:
    """The ``shape`` names of the models of a discriminated union of the schema (FluidBlock, Wall)."""
    models = typing.get_args(typing.get_args(union)[0])
    return {name for m in models for name in typing.get_args(m.model_fields["shape"].annotation)}


@pytest.mark.parametrize("union, registry, base", [(schema.FluidBlock, FLUID_SHAPES, FluidShape),
                                                   (schema.Wall, WALL_SHAPES, WallShape)])
def test_every_schema_shape_has_a_registered_shape_module_with_the_whole_interface(union, registry, base):
    assert set(registry) == _schema_shape_names(union)  # and no module for a shape the schema refuses
    for name, cls in registry.items():
        assert issubclass(cls, base) and not inspect.isabstract(cls), name
        assert cls.name == name and cls.__module__.startswith("floodsph.case.shapes.")
        assert cls.__doc__, name  # what it fills, in one line


@pytest.mark.parametrize("override, message", [
    ("fluid.0.shape=circle", "fluid[0].shape: unknown shape 'circle' (allowed: box, polygon, cylinder, pipe, mesh, level)"),
    ("wall.0.shape=circle", "wall[0].shape: unknown shape 'circle' (allowed: box, segment, block, plate, cylinder, "
                            "pipe, mesh, footprints, terrain, profile)"),
])
def test_an_unknown_shape_is_refused_by_the_schema_before_any_shape_module_is_asked(override, message):
    with pytest.raises(CaseConfigError) as err:
        load_case_config("hydrostatic", overrides=[override])
    assert message in str(err.value)


def test_a_shape_name_is_registered_once():
    with pytest.raises(ValueError, match="registered twice"):
        register_wall("box")(type("AnotherBox", (WallShape,), {}))
    assert WALL_SHAPES["box"].__name__ == "BoxWall"


def test_each_entry_gets_the_shape_of_its_name_with_the_case_lattice_and_its_layers():
    cfg = config_of("street-3d")
    walls = wall_shapes(cfg)
    assert [w.name for w in walls] == [w.shape for w in cfg.wall]
    assert [w.layers for w in walls] == [cfg.wall_layers(j) for j in range(len(cfg.wall))]
    assert all(w.model is e and w.lattice == Lattice(cfg.particles.dx, tuple(cfg.domain.min), "exact")
               for w, e in zip(walls, cfg.wall))
    assert [f.name for f in fluid_shapes(cfg)] == [f.shape for f in cfg.fluid]
    # the cross-shape rules go by the interface: the shells cut each other, the off-lattice walls join by distance
    assert [(w.shell, w.joins_by_distance) for w in walls] == [(False, True), (True, True), (False, False),
                                                              (False, False)]


def test_the_physics_package_does_not_import_the_case_builder():
    """Imports point down: case/ (the shapes' ghost surfaces) may use physics/, never the other way."""
    for path in (Path(floodsph.__file__).parent / "physics").glob("*.py"):
        text = path.read_text(encoding="utf-8")
        assert "floodsph.case" not in text and "from ..case" not in text, path.name
