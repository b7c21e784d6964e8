"""Many frames on a dask.distributed cluster: one svkit call per frame.

    from svkit.dask import map_frames
    table = map_frames("drive/", "out/", task="mesh", voxel_size=0.2)

Each frame's outputs are written atomically under `out_dir`, named after the
frame (the input's stem, or the frame index of a capture, as `svkit mesh`
names them):

- task="mesh": NAME.ply (the mesh `svkit mesh` writes for the frame) and
  NAME.json (the figures of LidarMeshResult.to_dict(), with "input" and
  "status").
- task="segment": NAME.txt (one instance label per point of the input file,
  as `svkit segment --labels` writes) and NAME.json.

NAME.json is written last, by rename, so a frame is done exactly when its
JSON file is there and says "status": "done"; such frames are skipped, so a
run that was killed resumes where it stopped. A frame that fails is reported
with its error and the others go on. Workers need svkit importable (the same
PYTHONPATH, or svkit installed by `cmake --install` on each machine).
"""
import json
import os
import pathlib
import tempfile

__all__ = ["map_frames", "TASKS"]

TASKS = ("mesh", "segment")
_CLOUD_SUFFIXES = (".pcd.bin", ".pcd", ".ply", ".xyz", ".txt", ".asc", ".pts", ".bin")
_CAPTURE_SUFFIXES = (".pcap", ".pcapng")


def _frame_name(path):
    name = pathlib.Path(path).name
    if name.endswith(".pcd.bin"):
        return name[: -len(".pcd.bin")]
    return pathlib.Path(name).stem


def _write_atomically(path, write):
    """write(tmp_path) into a temporary file beside `path`, then rename."""
    path = pathlib.Path(path)
    fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _outputs(out_dir, name, task):
    out_dir = pathlib.Path(out_dir)
    main = out_dir / (name + (".ply" if task == "mesh" else ".txt"))
    return main, out_dir / (name + ".json")


def _done_report(out_dir, name, task):
    """The JSON report of a finished frame, or None."""
    main, report = _outputs(out_dir, name, task)
    try:
        rep = json.loads(report.read_text())
    except (OSError, ValueError):
        return None
    if rep.get("status") != "done" or not main.exists():
        return None
    return rep


def _summary(name, source, status, report=None, error=None):
    row = {"frame": name, "input": source, "status": status}
    if report is not None:
        for key in ("points", "supervoxels", "vertices", "faces", "instances", "labelled_points"):
            if key in report:
                row[key] = report[key]
        if "timing_ms" in report:
            row["ms"] = report["timing_ms"].get("total", report["timing_ms"].get("segment"))
    if error is not None:
        row["error"] = error
    return row


def _run_frame(name, source, cloud, out_dir, task, params):
    """One frame on a worker: read (unless shipped), compute, write. Returns the
    summary row; failures are returned, not raised."""
    import numpy

    import svkit

    try:
        done = _done_report(out_dir, name, task)
        if done is not None:
            return _summary(name, source, "skipped", done)
        if cloud is None:
            cloud = svkit.read_point_cloud(source)
        params = dict(params)
        main, report_path = _outputs(out_dir, name, task)
        if task == "mesh":
            params.setdefault("sensor", cloud.sensor_origin or (0.0, 0.0, 0.0))
            r = svkit.reconstruct_lidar_frame(cloud, **params)
            svkit.write_mesh(main, r.mesh)
        else:
            params.setdefault("viewpoint", cloud.sensor_origin or (0.0, 0.0, 0.0))
            r = svkit.segment_instances(cloud, **params)
            labels = svkit.to_file_order(cloud, r.labels, 0)
            _write_atomically(main, lambda tmp: numpy.savetxt(tmp, labels, fmt="%d"))
        report = r.to_dict()
        if task == "mesh":
            report["sensor"] = list(params["sensor"])
        report.update(input=str(source), status="done")
        _write_atomically(report_path, lambda tmp: pathlib.Path(tmp).write_text(json.dumps(report, indent=2)))
        return _summary(name, source, "done", report)
    except Exception as e:  # the frame is reported; the run goes on
        return _summary(name, source, "failed", error=f"{type(e).__name__}: {e}")


def _frames(inputs):
    """(name, source, cloud or None) per frame, in order; capture frames are
    read here, one at a time."""
    if isinstance(inputs, (str, os.PathLike)):
        p = pathlib.Path(inputs)
        if p.is_dir():
            files = sorted(f for f in p.iterdir() if f.is_file() and f.name.lower().endswith(_CLOUD_SUFFIXES))
            if not files:
                raise FileNotFoundError(f"map_frames: folder {p} holds no point-cloud file")
            inputs = files
        elif p.name.lower().endswith(_CAPTURE_SUFFIXES):
            import svkit

            for frame in svkit.capture_frames(p):
                yield f"{frame.index:06d}", f"{p}#{frame.index}", frame.cloud
            return
        else:
            inputs = [p]
    names = set()
    for f in inputs:
        name = _frame_name(f)
        if name in names:
            raise ValueError(f"map_frames: two inputs are named {name!r}; their outputs would overwrite each other")
        names.add(name)
        yield name, str(f), None


def _check_params(task, params):
    """Raises svkit.InvalidArgument for a bad keyword before any frame is sent."""
    import numpy

    import svkit

    empty = numpy.zeros((0, 3))
    if task == "mesh":
        svkit.reconstruct_lidar_frame(empty, **params)
    else:
        svkit.segment_instances(empty, **params)


def _collect(future, futures, rows):
    """The row of a finished future; a lost worker fails its frame only."""
    i = futures.pop(future)
    try:
        rows[i] = future.result()
    except Exception as e:
        rows[i] = {"frame": None, "input": None, "status": "failed", "error": f"{type(e).__name__}: {e}"}


def _table(rows):
    try:
        import pandas
    except ImportError:
        return rows
    return pandas.DataFrame(rows)


def map_frames(inputs, out_dir, task="mesh", client=None, max_in_flight=None, **params):
    """Runs one svkit call per frame on a dask.distributed cluster.

    inputs: a list of point-cloud files, a folder of them (sorted by name), or
        a Velodyne capture (.pcap/.pcapng), whose frames are read here and
        sent to the workers.
    out_dir: output folder (created); see the module docstring for the files.
    task: "mesh" (reconstruct_lidar_frame) or "segment" (segment_instances).
    client: a distributed.Client; None = a local cluster made for the call
        (distributed.Client()) and closed after it.
    max_in_flight: frames submitted and not yet finished, at most; bounds the
        memory of a capture's frames; None = 2 per worker thread.
    params: keyword parameters of the task's svkit function (checked before
        any frame is sent). The sensor (mesh) / viewpoint (segment) defaults to
        each frame's sensor origin, as the CLI does; threads defaults to 1:
        the frames run in parallel on the workers' threads, and svkit's own
        threads on top of them would oversubscribe the cores.

    Returns a list of dicts (a pandas DataFrame when pandas is importable), one
    per frame in input order: frame, input, status ("done", "skipped" or
    "failed"), error (failed frames), and figures (points, faces or instances,
    ms).
    """
    if task not in TASKS:
        raise ValueError(f"map_frames: task must be one of {TASKS}, got {task!r}")
    params.setdefault("threads", 1)
    _check_params(task, params)
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    own_client = client is None
    if own_client:
        from distributed import Client

        client = Client()
    try:
        from distributed import as_completed

        if max_in_flight is None:
            max_in_flight = 2 * max(1, sum(client.nthreads().values()))
        rows, futures, pending = [], {}, as_completed()
        for i, (name, source, cloud) in enumerate(_frames(inputs)):
            rows.append(None)
            done = _done_report(out_dir, name, task)
            if done is not None:  # no need to ship it anywhere
                rows[i] = _summary(name, source, "skipped", done)
                continue
            while pending.count() >= max_in_flight:
                _collect(next(pending), futures, rows)
            if cloud is not None:  # a capture's frame goes straight to a worker, not through the scheduler
                cloud = client.scatter(cloud)
            f = client.submit(_run_frame, name, source, cloud, str(out_dir), task, params, pure=False)
            futures[f] = i
            pending.add(f)
        for f in pending:
            _collect(f, futures, rows)
        return _table(rows)
    finally:
        if own_client:
            client.close()
