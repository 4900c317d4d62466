"""Opens a RenderDoc capture with python3-renderdoc's replay API and prints what tests/capture.rs
checks, as JSON: the action tree (markers and draws, in order), every draw's counts, the
resources' debug names, and the depth attachment's texels at the end of the frame.

Run with Debian's /usr/bin/python3 (the module is in /usr/lib/python3/dist-packages):
    /usr/bin/python3 tests/capture_replay.py CAPTURE.rdc DEPTH_WIDTH DEPTH_HEIGHT
"""
import json
import struct
import sys

import renderdoc as rd


def ok(status):
    # RenderDoc 1.24 returns ResultDetails (older versions a ReplayStatus enum).
    return status.OK() if hasattr(status, "OK") else "Succeeded" in str(status)


def walk(actions, sfile, depth, out):
    for a in actions:
        flags = a.flags
        entry = {
            "name": a.GetName(sfile),
            "depth": depth,
            "event": a.eventId,
            "marker": bool(flags & rd.ActionFlags.PushMarker),
            "draw": bool(flags & rd.ActionFlags.Drawcall),
            "indexed": bool(flags & rd.ActionFlags.Indexed),
            "indirect": bool(flags & rd.ActionFlags.Indirect),
            "num_indices": a.numIndices,
            "num_instances": a.numInstances,
        }
        out.append(entry)
        walk(a.children, sfile, depth + 1, out)


def main():
    path, width, height = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    rd.InitialiseReplay(rd.GlobalEnvironment(), [])
    cap = rd.OpenCaptureFile()
    status = cap.OpenFile(path, "", None)
    if not ok(status):
        raise SystemExit(f"opening {path}: {status}")
    if cap.LocalReplaySupport() != rd.ReplaySupport.Supported:
        raise SystemExit(f"{path}: local replay not supported")
    status, controller = cap.OpenCapture(rd.ReplayOptions(), None)
    if not ok(status):
        raise SystemExit(f"replaying {path}: {status}")
    sfile = controller.GetStructuredFile()
    actions = []
    walk(controller.GetRootActions(), sfile, 0, actions)
    names = sorted({r.name for r in controller.GetResources()})

    # The end of the frame: every command replayed.
    last = max(a["event"] for a in actions)
    controller.SetFrameEvent(last, True)
    depth = None
    for t in controller.GetTextures():
        fmt = str(t.format.Name())
        if t.width == width and t.height == height and fmt.startswith("D32"):
            data = controller.GetTextureData(t.resourceId, rd.Subresource(0, 0, 0))
            n = width * height
            texels = struct.unpack(f"<{n}f", bytes(data)[: 4 * n])
            depth = {"format": fmt, "texels": list(texels)}
            break
    # SetCaptureFileComments writes the Notes section: JSON with a "comments" string.
    notes = None
    section = cap.FindSectionByType(rd.SectionType.Notes)
    if section >= 0:
        notes = json.loads(bytes(cap.GetSectionContents(section)).decode("utf-8")).get("comments")
    print(json.dumps({
        "comments": notes,
        "actions": actions,
        "resources": names,
        "depth": depth,
    }))
    controller.Shutdown()
    cap.Shutdown()
    rd.ShutdownReplay()


if __name__ == "__main__":
    main()
