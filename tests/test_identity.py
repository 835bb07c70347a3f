"""Identity is kept across restructurings: spec hashes (= run ids), bed keys and the run ids of the
example campaigns are the values the code gave before issue 14's restructuring (recorded then and
hard-coded here). A changed value means cached beds and finished campaign runs would be redone."""
from __future__ import annotations

import pytest

from orchestrator.campaign.model import expand, load_campaign
from orchestrator import scene as S

from helpers import ROOT

# key: preset|backend|g_eff (None: the preset's)|--set items
# The LIGGGHTS spec hashes were re-recorded when its sink template stopped using `$(c_ke:%.6e)`
# (a format LIGGGHTS 3.8 has not got; the template's content is part of the hash); their bed keys
# are the ones recorded first.
SPEC_HASH = {
    'ci|lammps|None|': '59a41b8287987de9',
    'ci|lammps|None|seed=7': 'afbc5ae865b4f185',
    'ci|lammps|moon|': '2df510b77da6ef5a',
    'ci|lammps|moon|seed=7': '85639b651dfe7ca1',
    'ci|liggghts|None|': 'f9e93dd3b999f5db',
    'ci|liggghts|None|seed=7': '9257b19f7038831b',
    'ci|liggghts|moon|': 'ea3c34504d644d01',
    'ci|liggghts|moon|seed=7': 'f4c58efa95facb96',
    'paper|lammps|None|': '97c50b44fe6caa58',
    'paper|lammps|None|seed=7': '30ffc398b3b14c46',
    'paper|lammps|moon|': '3ca86c3ef7d88778',
    'paper|lammps|moon|seed=7': '018e6cde942fe7c3',
    'paper|liggghts|None|': '98cb197515e5e851',
    'paper|liggghts|None|seed=7': '4c6fd15c1d19b884',
    'paper|liggghts|moon|': '386f04058379844c',
    'paper|liggghts|moon|seed=7': 'adeeb1dd746b18ad',
    'paper-fast|lammps|None|': '84a47b700b71f799',
    'paper-fast|lammps|None|seed=7': '0c601f91b69cf189',
    'paper-fast|lammps|moon|': 'fe4fcd29a0a9158e',
    'paper-fast|lammps|moon|seed=7': '78b90ac839c0eb99',
    'paper-fast|liggghts|None|': 'b4bed461427e6f09',
    'paper-fast|liggghts|None|seed=7': '91a09ade6bac7836',
    'paper-fast|liggghts|moon|': '0462bfa787a9d9e0',
    'paper-fast|liggghts|moon|seed=7': 'd133830038b6c505',
    'quick|lammps|None|': 'a9665c2495061f94',
    'quick|lammps|None|seed=7': 'fde0b26c5c7ce867',
    'quick|lammps|moon|': 'ef52b7c18e4b8d3f',
    'quick|lammps|moon|seed=7': '993f8f256c67fb06',
    'quick|liggghts|None|': 'c244bb50dfb146fb',
    'quick|liggghts|None|seed=7': '20aee3341145aefa',
    'quick|liggghts|moon|': '8cef3d3395049f7b',
    'quick|liggghts|moon|seed=7': 'c6ceec81380f718a',
    'standard|lammps|None|': '6ad308894e32f3b9',
    'standard|lammps|None|seed=7': '3b3e642721e1b302',
    'standard|lammps|moon|': '76eb4cd5980d0f7e',
    'standard|lammps|moon|seed=7': 'b5fd3c7393543b4f',
    'standard|liggghts|None|': 'e66bc21b1257ac9a',
    'standard|liggghts|None|seed=7': 'a6f15e64f06be3de',
    'standard|liggghts|moon|': '8f9f445af5bd64b1',
    'standard|liggghts|moon|seed=7': '332d3fecb3568ade',
}

BED_KEY = {
    'ci|lammps|None|': 'fd8c44c3d610a8e3',
    'ci|lammps|None|seed=7': 'a411a270842073d3',
    'ci|lammps|moon|': 'fd8c44c3d610a8e3',
    'ci|lammps|moon|seed=7': 'a411a270842073d3',
    'ci|liggghts|None|': 'c64c8874f9526ee1',
    'ci|liggghts|None|seed=7': 'a0bb417e01ba8ab0',
    'ci|liggghts|moon|': 'c64c8874f9526ee1',
    'ci|liggghts|moon|seed=7': 'a0bb417e01ba8ab0',
    'paper|lammps|None|': '0dda40afdcfbf1d1',
    'paper|lammps|None|seed=7': '4e1edc8fd290c78b',
    'paper|lammps|moon|': '0dda40afdcfbf1d1',
    'paper|lammps|moon|seed=7': '4e1edc8fd290c78b',
    'paper|liggghts|None|': '2500c74713b5294f',
    'paper|liggghts|None|seed=7': 'd8776e3a53b1dfa4',
    'paper|liggghts|moon|': '2500c74713b5294f',
    'paper|liggghts|moon|seed=7': 'd8776e3a53b1dfa4',
    'paper-fast|lammps|None|': '397837f7cb558264',
    'paper-fast|lammps|None|seed=7': '585d4718534c514a',
    'paper-fast|lammps|moon|': '397837f7cb558264',
    'paper-fast|lammps|moon|seed=7': '585d4718534c514a',
    'paper-fast|liggghts|None|': 'b940f673927e6bb8',
    'paper-fast|liggghts|None|seed=7': 'e06b65d8b810f7b6',
    'paper-fast|liggghts|moon|': 'b940f673927e6bb8',
    'paper-fast|liggghts|moon|seed=7': 'e06b65d8b810f7b6',
    'quick|lammps|None|': '157204af6cbce692',
    'quick|lammps|None|seed=7': 'd59d732505eee4b0',
    'quick|lammps|moon|': '157204af6cbce692',
    'quick|lammps|moon|seed=7': 'd59d732505eee4b0',
    'quick|liggghts|None|': 'd7fd40b27ec04c64',
    'quick|liggghts|None|seed=7': 'c27e0c9a073ba157',
    'quick|liggghts|moon|': 'd7fd40b27ec04c64',
    'quick|liggghts|moon|seed=7': 'c27e0c9a073ba157',
    'standard|lammps|None|': '41392da52818a99d',
    'standard|lammps|None|seed=7': '8d31b2f2eb963fce',
    'standard|lammps|moon|': '41392da52818a99d',
    'standard|lammps|moon|seed=7': '8d31b2f2eb963fce',
    'standard|liggghts|None|': 'f17b6b5030c93995',
    'standard|liggghts|None|seed=7': 'ed1f3d7d391d10d9',
    'standard|liggghts|moon|': 'f17b6b5030c93995',
    'standard|liggghts|moon|seed=7': 'ed1f3d7d391d10d9',
}

CAMPAIGN_RUN_IDS = {
    'demo': ['2df510b77da6ef5a', '62e6440d2adaace3', 'c5d8837e643ad3f5', '23ed4f0880b0bd81', '0e6de6720728e0f4', 'a14ce906cf1de717', '59a41b8287987de9', '20814c0231ce97ec', '7d033fe62e86150b', 'd5d862fd33be4d87', 'ba4d0fccdcd77cd4', 'a18b3f06242f1665', 'aecce528be62c06c', '6aab0d8f0c44b1cd', '9859b2b9b279f751'],
    'paper_study': ['2b1836a00f94befd', '85ca3d01622fffce', '7035b3383804e136', '1e6cc281522440e8', '35a626a488c3525d', 'd4b01c73752c5927', '76eb4cd5980d0f7e', 'aae2d3fa73523999', '8e8bee40abef3827', '2315d020b2b6c256', '4b0e56492a62a47c', 'ae036c22fd8809c0', '6ad308894e32f3b9', '2fbf3bfd0a122f92', 'ffe7de6769bd83b7', 'f16987deef8afc52', 'a6eb852734380bff', '6a42f53d1f8d8508', '328e3b23f1a2d262', 'e064a9b5decc0929', 'ac526103209211c6'],
    # re-recorded when the preset quick packed to its target by volume (commit "packing by solid volume")
    'mass_sweep': ['721a1e1956244781', '6243da7b6f8a8018', '1a4f73767dd10bef', '33d5c522dba25923', '353af460b25739fd', 'd61c3812735972a2', 'a3c77e01f5b13a6b', '510dc749c3559b3d', 'a11ff3cc804450f1', 'f2eb2c6edd88f765', '6948bd055eb559b5', '63d3ba5da35ff1e3', '95807e779bfc502c', '3b9630591bfb293f', '086a31462945aa67', '7ecd8c8611247b93', '4115573c4870d3dd', '11372dac0d070450', 'bfef5c57b3b1813d', '23615587db0c7b40'],
}


# The preset paper-fast moved on (the sink at 0.35 T_R, a first settling friction; its own commit says
# why) after these values were recorded; the scene they belong to is kept as a file, which the
# full-scale study's campaigns name, so its keys are checked there.
# The presets quick and paper moved on too (settle.packing_measure = "volume", quick packed to its
# target; commit "packing by solid volume"): their recorded scenes are kept under tests/data/scenes.
SCENE_SOURCE = {"paper-fast": str(ROOT / "examples" / "scenes" / "paper-fast-v1.toml"),
                "quick": str(ROOT / "tests" / "data" / "scenes" / "quick-v1.toml"),
                "paper": str(ROOT / "tests" / "data" / "scenes" / "paper-v1.toml")}


def _scene(key: str):
    preset, backend, g, sets = key.split("|")
    kw = {} if g == "None" else {"g_eff": g}
    return S.load_scene(SCENE_SOURCE.get(preset, preset), sets=[s for s in sets.split(",") if s], **kw), backend


@pytest.mark.parametrize("key", sorted(SPEC_HASH))
def test_spec_hash_and_bed_key_unchanged(key):
    scene, backend = _scene(key)
    assert S.spec_hash(scene, backend) == SPEC_HASH[key]
    assert S.bed_key(scene, backend) == BED_KEY[key]


@pytest.mark.parametrize("name", sorted(CAMPAIGN_RUN_IDS))
def test_campaign_run_ids_unchanged(name):
    runs = expand(load_campaign(ROOT / "examples" / f"{name}.toml"))
    assert [r.run_id for r in runs] == CAMPAIGN_RUN_IDS[name]
