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
# Every spec hash (and the campaigns' run ids) were re-recorded when the at-rest test started to
# slide
# its window on by a tenth of it (templates/*/stop.j2, issue 29): a shipped template's content is
# part
# of the run id. No bed key changed (the bed deck does not include stop.j2).
# The LIGGGHTS spec hashes and bed keys were re-recorded when its shipped contact.j2 and walls.j2
# switched tangential damping off (issue 26: frictional beds at 0.3 T_R never came to rest); the
# keys
# of before are those of examples/templates/liggghts-tangential-damping-on. LAMMPS's did not move.
SPEC_HASH = {
    "ci|lammps|None|": "5381b185267c84a6",
    "ci|lammps|None|seed=7": "10be7bfe9374e888",
    "ci|lammps|moon|": "c7daa600ebc031fb",
    "ci|lammps|moon|seed=7": "b0756ab08a7e294d",
    "ci|liggghts|None|": "cd921b9cfe674085",
    "ci|liggghts|None|seed=7": "09b1bf63140237ee",
    "ci|liggghts|moon|": "c77b8746c6f665b7",
    "ci|liggghts|moon|seed=7": "219bb48145198061",
    "paper|lammps|None|": "bd7697880dd4e16a",
    "paper|lammps|None|seed=7": "e0d5d226fc4e83dd",
    "paper|lammps|moon|": "d0b981a70cdf5617",
    "paper|lammps|moon|seed=7": "35b8bd007c4429b1",
    "paper|liggghts|None|": "b9149f290903f3cd",
    "paper|liggghts|None|seed=7": "906a4550a2c30ee2",
    "paper|liggghts|moon|": "d4e5c482b5ae875d",
    "paper|liggghts|moon|seed=7": "f55db0951983e58d",
    "paper-fast|lammps|None|": "6ec71d55cb4567ff",
    "paper-fast|lammps|None|seed=7": "7a76f18d900c6a34",
    "paper-fast|lammps|moon|": "bb123b293d6971c9",
    "paper-fast|lammps|moon|seed=7": "407f7d20208172ca",
    "paper-fast|liggghts|None|": "ffcdf4f8e782db2c",
    "paper-fast|liggghts|None|seed=7": "af461d33f8bb04e0",
    "paper-fast|liggghts|moon|": "14c33cfdb537f1fb",
    "paper-fast|liggghts|moon|seed=7": "0b7f101a4a883e79",
    "quick|lammps|None|": "5eba0536a3e85e90",
    "quick|lammps|None|seed=7": "69e39e8a98232b94",
    "quick|lammps|moon|": "270402eef754a6e1",
    "quick|lammps|moon|seed=7": "ac4328d8ef9c198b",
    "quick|liggghts|None|": "e754723165a0e129",
    "quick|liggghts|None|seed=7": "0d28dd61e34478c9",
    "quick|liggghts|moon|": "6caffde548e664bc",
    "quick|liggghts|moon|seed=7": "e8d773d73bf657b4",
    "standard|lammps|None|": "93a87c45767ba3ab",
    "standard|lammps|None|seed=7": "4003cc4a426b7f3d",
    "standard|lammps|moon|": "8a7ce648e8294053",
    "standard|lammps|moon|seed=7": "a840993eac6eccb9",
    "standard|liggghts|None|": "d33dadb3e2340240",
    "standard|liggghts|None|seed=7": "baed643205b94a51",
    "standard|liggghts|moon|": "ec48623812c1c280",
    "standard|liggghts|moon|seed=7": "59d8bd924cde2349",
}

BED_KEY = {
    "ci|lammps|None|": "fd8c44c3d610a8e3",
    "ci|lammps|None|seed=7": "a411a270842073d3",
    "ci|lammps|moon|": "fd8c44c3d610a8e3",
    "ci|lammps|moon|seed=7": "a411a270842073d3",
    "ci|liggghts|None|": "77e9a87ef193930c",
    "ci|liggghts|None|seed=7": "66f5b2ded02f0f24",
    "ci|liggghts|moon|": "77e9a87ef193930c",
    "ci|liggghts|moon|seed=7": "66f5b2ded02f0f24",
    "paper|lammps|None|": "0dda40afdcfbf1d1",
    "paper|lammps|None|seed=7": "4e1edc8fd290c78b",
    "paper|lammps|moon|": "0dda40afdcfbf1d1",
    "paper|lammps|moon|seed=7": "4e1edc8fd290c78b",
    "paper|liggghts|None|": "346989d4c7f5748c",
    "paper|liggghts|None|seed=7": "e3b90da461503541",
    "paper|liggghts|moon|": "346989d4c7f5748c",
    "paper|liggghts|moon|seed=7": "e3b90da461503541",
    "paper-fast|lammps|None|": "397837f7cb558264",
    "paper-fast|lammps|None|seed=7": "585d4718534c514a",
    "paper-fast|lammps|moon|": "397837f7cb558264",
    "paper-fast|lammps|moon|seed=7": "585d4718534c514a",
    "paper-fast|liggghts|None|": "bfec5e19ebae45f7",
    "paper-fast|liggghts|None|seed=7": "e6af999fb68de6aa",
    "paper-fast|liggghts|moon|": "bfec5e19ebae45f7",
    "paper-fast|liggghts|moon|seed=7": "e6af999fb68de6aa",
    "quick|lammps|None|": "157204af6cbce692",
    "quick|lammps|None|seed=7": "d59d732505eee4b0",
    "quick|lammps|moon|": "157204af6cbce692",
    "quick|lammps|moon|seed=7": "d59d732505eee4b0",
    "quick|liggghts|None|": "db4f44d13fe0a318",
    "quick|liggghts|None|seed=7": "db650de2e5798781",
    "quick|liggghts|moon|": "db4f44d13fe0a318",
    "quick|liggghts|moon|seed=7": "db650de2e5798781",
    "standard|lammps|None|": "41392da52818a99d",
    "standard|lammps|None|seed=7": "8d31b2f2eb963fce",
    "standard|lammps|moon|": "41392da52818a99d",
    "standard|lammps|moon|seed=7": "8d31b2f2eb963fce",
    "standard|liggghts|None|": "359d521cafff4354",
    "standard|liggghts|None|seed=7": "3dc32df25b0c7e85",
    "standard|liggghts|moon|": "359d521cafff4354",
    "standard|liggghts|moon|seed=7": "3dc32df25b0c7e85",
}

CAMPAIGN_RUN_IDS = {
    "demo": [
        "c7daa600ebc031fb",
        "1c251b90fe877288",
        "b4c3e9e804645129",
        "9acd6adb6e97c21d",
        "5c7315ada26a1a61",
        "efce72236cc1a6db",
        "5381b185267c84a6",
        "bbb75923c905d72a",
        "17cd47209da1e3c3",
        "3f13acc4cde06ab1",
        "e3b008ba6c5d41bd",
        "995e296ad37b67f7",
        "d04848f4933a1938",
        "d3973e4c53fb45ac",
        "36399ed631c04fec",
    ],
    "paper_study": [
        "50d3b0b03249b7c2",
        "d8e4b4fdda124617",
        "8287f16f58a7e14d",
        "09e9ad626c1254cd",
        "d80505ef419eec53",
        "b9d79a72e4ce473c",
        "8a7ce648e8294053",
        "c311a0327e020dc6",
        "87be1e650a86c40c",
        "2be543c399367d4e",
        "234047349714536b",
        "87333c2feb8894b0",
        "93a87c45767ba3ab",
        "3ed0d7055b0621b9",
        "f49dd8ad369815c1",
        "7d331b478279ee05",
        "77dbefb4b04bccf5",
        "dc4e3917f5be97d9",
        "05cda570f6917ef7",
        "56684e3c93efe0ad",
        "e43261d3edc3513a",
    ],
    # re-recorded when the preset quick packed to its target by volume (commit "packing by solid
    # volume")
    "mass_sweep": [
        "aee70bea2e778a16",
        "2ea8457d4b60b42d",
        "4d950bc4b41e9985",
        "2939c9b90d32b855",
        "950870e0487403d8",
        "53de501dc1e96a7e",
        "5b5e676e0fc4008c",
        "bcd5f141081ff6b5",
        "b9337009eec856ff",
        "cd7e5381cc1595a2",
        "0c49ee306d3760ee",
        "8f7a38cf9a3169b4",
        "ccc5e58dd37da12d",
        "32762e4d3c0c7858",
        "d008e1e651d52bec",
        "b2d3fefb0ab70ec6",
        "2dde334269c32076",
        "3fd7df2596e61533",
        "80f41928df29bfa7",
        "1122a16efa4323d3",
    ],
}


# The preset paper-fast moved on (the sink at 0.35 T_R, a first settling friction; its own commit
# says
# why) after these values were recorded; the scene they belong to is kept as a file, which the
# full-scale study's campaigns name, so its keys are checked there.
# The presets quick and paper moved on too (settle.packing_measure = "volume", quick packed to its
# target; commit "packing by solid volume"): their recorded scenes are kept under tests/data/scenes.
SCENE_SOURCE = {
    "paper-fast": str(ROOT / "examples" / "scenes" / "paper-fast-v1.toml"),
    "quick": str(ROOT / "tests" / "data" / "scenes" / "quick-v1.toml"),
    "paper": str(ROOT / "tests" / "data" / "scenes" / "paper-v1.toml"),
}


def _scene(key: str):
    preset, backend, g, sets = key.split("|")
    kw = {} if g == "None" else {"g_eff": g}
    return S.load_scene(
        SCENE_SOURCE.get(preset, preset), sets=[s for s in sets.split(",") if s], **kw
    ), backend


@pytest.mark.parametrize("key", sorted(SPEC_HASH))
def test_spec_hash_and_bed_key_unchanged(key):
    scene, backend = _scene(key)
    assert S.spec_hash(scene, backend) == SPEC_HASH[key]
    assert S.bed_key(scene, backend) == BED_KEY[key]


@pytest.mark.parametrize("name", sorted(CAMPAIGN_RUN_IDS))
def test_campaign_run_ids_unchanged(name):
    runs = expand(load_campaign(ROOT / "examples" / f"{name}.toml"))
    assert [r.run_id for r in runs] == CAMPAIGN_RUN_IDS[name]
