"""Reads the YAML that imavm_sim writes (scenario.yaml) without PyYAML: Debian's python3-yaml is not
among the project's dependencies, and the emitted subset (block mappings, block sequences of
mappings, flow sequences of numbers, scalars) is small."""


def _scalar(v):
    v = v.strip()
    if v in ("", "~", "null"):
        return None
    if v in ("true", "false"):
        return v == "true"
    if v.startswith("[") and v.endswith("]"):
        inner = v[1:-1].strip()
        if not inner:
            return []
        parts, depth, cur = [], 0, ""
        for ch in inner:
            if ch == "[":
                depth += 1
            elif ch == "]":
                depth -= 1
            if ch == "," and depth == 0:
                parts.append(cur)
                cur = ""
            else:
                cur += ch
        parts.append(cur)
        return [_scalar(p) for p in parts]
    try:
        return int(v)
    except ValueError:
        pass
    try:
        return float(v)
    except ValueError:
        return v.strip("\"'")


def _parse(lines, i, indent):
    """Parses the block starting at lines[i] with the given indent; returns (value, next index)."""
    if i < len(lines) and lines[i][1].startswith("["):  # a flow sequence on its own line, e.g. []
        return _scalar(lines[i][1]), i + 1
    if i < len(lines) and lines[i][1].startswith("- "):
        seq = []
        while i < len(lines) and lines[i][0] == indent and lines[i][1].startswith("- "):
            body = lines[i][1][2:]
            if ":" in body and not body.startswith("["):
                # a mapping item: re-parse with the dash replaced by spaces
                lines[i] = (indent + 2, body)
                val, i = _parse(lines, i, indent + 2)
                seq.append(val)
            else:
                seq.append(_scalar(body))
                i += 1
        return seq, i
    out = {}
    while i < len(lines) and lines[i][0] == indent:
        text = lines[i][1]
        key, _, rest = text.partition(":")
        rest = rest.strip()
        i += 1
        if rest:
            out[key.strip()] = _scalar(rest)
        elif i < len(lines) and lines[i][0] > indent:
            out[key.strip()], i = _parse(lines, i, lines[i][0])
        elif i < len(lines) and lines[i][0] == indent and lines[i][1].startswith("- "):
            out[key.strip()], i = _parse(lines, i, indent)
        else:
            out[key.strip()] = None
    return out, i


def load(path):
    lines = []
    with open(path) as f:
        for raw in f:
            s = raw.split(" #", 1)[0].rstrip() if not raw.lstrip().startswith("#") else ""
            if s.strip():
                lines.append((len(s) - len(s.lstrip()), s.strip()))
    val, _ = _parse(lines, 0, lines[0][0] if lines else 0)
    return val
