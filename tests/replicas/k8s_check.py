"""Checks Kubernetes manifests offline against the API's model classes of python3-kubernetes
(client 22.6, the Kubernetes 1.22 API), since kubectl cannot validate without a cluster: each
document's apiVersion and kind must name a model (apps/v1 StatefulSet: V1StatefulSet), every
field must be one its model has, with a value of the field's type, and every field the model
requires must be there.

usage: /usr/bin/python3 tests/replicas/k8s_check.py deploy/k8s/*.yaml
Exit 0 when every document is valid, else 1 with one line per problem:
    FILE: document N (KIND NAME): PATH: what is wrong
"""
import re
import sys

import kubernetes.client as k8s
import yaml

# the model type names of python3-kubernetes and the YAML values they take
PRIMITIVES = {"str": (str,), "int": (int,), "float": (int, float), "bool": (bool,),
              "datetime": (str,), "date": (str,)}


def model_name(doc):
    """V1StatefulSet for apiVersion apps/v1, kind StatefulSet; None when either is missing."""
    api, kind = doc.get("apiVersion"), doc.get("kind")
    if not isinstance(api, str) or not isinstance(kind, str):
        return None
    version = api.split("/")[-1]
    return version[:1].upper() + version[1:] + kind


def check_value(value, type_name, path, problems):
    """Appends to `problems` what makes `value` not a `type_name` (a model type string)."""
    if value is None or type_name == "object":  # null is unset; object: any value (IntOrString)
        return
    if type_name in PRIMITIVES:
        ok = isinstance(value, PRIMITIVES[type_name])
        if type_name in ("int", "float") and isinstance(value, bool):
            ok = False
        if not ok:
            problems.append(f"{path}: {value!r} is not of type {type_name}")
        return
    item = re.fullmatch(r"list\[(.+)\]", type_name)
    if item:
        if not isinstance(value, list):
            problems.append(f"{path}: {value!r} is not a list of {item.group(1)}")
            return
        for i, v in enumerate(value):
            check_value(v, item.group(1), f"{path}[{i}]", problems)
        return
    entry = re.fullmatch(r"dict\(str, (.+)\)", type_name)
    if entry:
        if not isinstance(value, dict):
            problems.append(f"{path}: {value!r} is not a map of {entry.group(1)}")
            return
        for k, v in value.items():
            check_value(v, entry.group(1), f"{path}[{k!r}]", problems)
        return
    check_model(value, getattr(k8s, type_name), path, problems)


def check_model(value, cls, path, problems):
    if not isinstance(value, dict):
        problems.append(f"{path}: {value!r} is not a {cls.__name__} object")
        return
    fields = {json: name for name, json in cls.attribute_map.items()}
    for key, v in value.items():
        if key not in fields:
            problems.append(f"{path}.{key}: {cls.__name__} has no field {key!r}")
            continue
        check_value(v, cls.openapi_types[fields[key]], f"{path}.{key}", problems)


def check_document(doc):
    """The problems of one manifest document, [] when it is valid."""
    if not isinstance(doc, dict):
        return [f"not a mapping but {type(doc).__name__}"]
    name = model_name(doc)
    cls = getattr(k8s, name, None) if name else None
    if cls is None:
        return [f"apiVersion {doc.get('apiVersion')!r} kind {doc.get('kind')!r} is no model "
                f"of the Kubernetes {k8s.__name__} API"]
    problems = []
    check_model(doc, cls, doc["kind"], problems)
    if not problems:
        # the models' own checks: required fields and enumerations
        try:
            k8s.ApiClient()._ApiClient__deserialize(doc, name)
        except (ValueError, TypeError) as e:
            problems.append(f"{doc['kind']}: {e}")
    return problems


def check_file(path):
    """(documents, problems) of one YAML file; problems name the file and the document."""
    with open(path, encoding="utf-8") as f:
        try:
            docs = [d for d in yaml.safe_load_all(f) if d is not None]
        except yaml.YAMLError as e:
            return [], [f"{path}: not YAML: {e}"]
    problems = []
    for i, doc in enumerate(docs, 1):
        meta = doc.get("metadata", {}) if isinstance(doc, dict) else {}
        what = f"{doc.get('kind') if isinstance(doc, dict) else '?'} {meta.get('name', '?')}"
        problems += [f"{path}: document {i} ({what}): {p}" for p in check_document(doc)]
    if not docs:
        problems.append(f"{path}: holds no document")
    return docs, problems


def main(paths):
    if not paths:
        print(__doc__, file=sys.stderr)
        return 2
    problems = []
    for path in paths:
        problems += check_file(path)[1]
    for p in problems:
        print(p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
