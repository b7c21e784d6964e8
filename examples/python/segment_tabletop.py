"""Segment a tabletop scene into object instances and score it against the
labels the file carries (mOSD: labels >= 10 are objects).

    PYTHONPATH=build/python /usr/bin/python3 examples/python/segment_tabletop.py data/tabletop/test57.pcd out/test57.txt
"""
import sys

import numpy as np

import svkit


def main(scene_path, labels_path):
    cloud = svkit.read_point_cloud(scene_path)
    r = svkit.segment_instances(cloud, voxel_size=0.0075, seed_size=0.03, viewpoint=cloud.sensor_origin or (0, 0, 0))
    # One label per point of the file (its NaN points are background), as `svkit segment --labels` writes.
    predicted = svkit.to_file_order(cloud, r.labels, 0)
    np.savetxt(labels_path, predicted, fmt="%d")
    truth = svkit.to_file_order(cloud, cloud.labels, 0)
    score = svkit.score_segmentation(truth, predicted, background_below=10)
    print(f"{scene_path}: {r.instances} instances; {score.gt_instances} objects in the ground truth")
    print(f"mean precision {score.mean_precision:.3f}, mean recall {score.mean_recall:.3f}, "
          f"mean IoU {score.mean_iou:.3f}, recognition rate {score.recognition_rate:.3f}")
    print(f"wrote {labels_path}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
