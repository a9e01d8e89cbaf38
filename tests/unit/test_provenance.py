"""What a provenance record says about the machine: the CPU whose kernels trained a model."""

from __future__ import annotations

from safediff_core.utils.provenance import cpu_description, machine_description

ZEN5 = """processor\t: 0
vendor_id\t: AuthenticAMD
cpu family\t: 26
model\t\t: 2
model name\t: AMD EPYC
flags\t\t: fpu sse sse2 avx avx2 avx512f avx512bw

processor\t: 1
model name\t: something else
flags\t\t: fpu
"""
ZEN3 = ZEN5.replace("cpu family\t: 26", "cpu family\t: 25").replace(" avx512f avx512bw", "")
ARM = "processor\t: 0\nFeatures\t: fp asimd evtstrm\nCPU implementer\t: 0x41\n"


def test_the_cpu_is_named_by_model_family_and_widest_vector_unit(tmp_path):
    cases = {"zen5": ZEN5, "zen3": ZEN3, "arm": ARM}
    described = {}
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
        described[name] = cpu_description(tmp_path / name)
    assert described["zen5"] == "AMD EPYC, family 26 model 2, avx512f"  # the first processor's block only
    assert described["zen3"] == "AMD EPYC, family 25 model 2, avx2"
    assert described["arm"].endswith(", asimd") and "family" not in described["arm"]
    assert cpu_description(tmp_path / "absent") is None


def test_the_machine_record_keeps_its_timing_fields():
    record = machine_description()
    assert {"platform", "processor", "cpu_count", "python"} <= set(record)
    assert record["cpu_count"] >= 1
