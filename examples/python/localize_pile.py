"""Localise the parts of a synthetic pile: segment the depth scan, register the
part template to every segment, and compare the poses with the truth.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/localize_pile.py 1 4
"""
import sys

import numpy as np

import svkit


def main(seed, parts):
    pile = svkit.synth_bin(part="tee", seed=seed, parts=parts)  # millimetres
    seg = svkit.segment_instances(pile.cloud, voxel_size=2.0, seed_size=8.0)
    template = pile.part_template.cloud
    found = svkit.localize_instances(pile.cloud, seg.labels, template, viewpoint=pile.cloud.sensor_origin or (0, 0, 0))
    print(f"{parts} parts, {seg.instances} segments, high-match rate {found.high_registration_rate:.2f}")
    truth = pile.cloud.labels
    for inst in found.instances:
        members = seg.labels == inst.label
        part = np.bincount(truth[members]).argmax()  # the true part most of the segment belongs to
        if part == 0 or not inst.success:
            print(f"  segment {inst.label}: {'background' if part == 0 else inst.message}")
            continue
        shift = np.linalg.norm(inst.pose[:3, 3] - pile.poses[part - 1][:3, 3])
        print(f"  segment {inst.label} -> part {part}: fitness {inst.fitness_mse:.2f} mm^2, "
              f"position off by {shift:.1f} mm")


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]))
