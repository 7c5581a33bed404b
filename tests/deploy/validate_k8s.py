#!/usr/bin/python3
"""Static validation of the Kubernetes manifests of deploy/k8s/base (no cluster, no kubectl needed).

  validate_k8s.py --dir deploy/k8s/base            the kustomization and the files it lists
  validate_k8s.py --rendered FILE                  a `kubectl kustomize` output (multi-document)

Contract
- Every document is checked against a hand-written schema of its kind (apiVersion, kind, the
  required fields, the type of every field covered); an unknown key at a covered level is an
  error (a typo like `readinesProbe` fails). Kinds: Namespace, ConfigMap, Service, StatefulSet,
  Deployment, PodDisruptionBudget (policy/v1) and the Kustomization itself.
- Cross checks: workload selectors match their template labels; every Service and PDB selector
  selects a workload; Service targetPorts and probe ports name/number a container port (grpc
  probes must use a number); the StatefulSet's serviceName is a headless Service; volumes
  reference existing ConfigMaps and every volumeMount a volume; kustomization resources exist
  and every .yaml of the directory is listed; vortexd replicas get --replica-id $(POD_NAME) from
  metadata.name; terminationGracePeriodSeconds exceeds the drain-timeout of vortexd.conf; the
  router ConfigMap is what deploy/nginx/render.py --k8s-configmap renders and names exactly the
  StatefulSet's replicas, headless Service and namespace.
- validate(documents) returns a list of error strings (empty = valid); the CLI prints them and
  exits 1 when there are any, 0 otherwise (with a one-line summary).
"""
import argparse
import os
import re
import sys

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(REPO, "deploy", "nginx"))

# ---- a tiny schema language -------------------------------------------------------------------
# A schema is: a type name ("str", "int", "bool", "quantity", "int-or-str", "any", "labels" =
# map of str to str), a list [schema] (every item), or a dict {"key": schema, "!required": [keys]}.
# Dicts reject unknown keys; "any" accepts anything (levels this validator does not cover).

LABELS = "labels"
METADATA = {"name": "str", "namespace": "str", "labels": LABELS, "annotations": LABELS, "!required": ["name"]}
TEMPLATE_METADATA = {"labels": LABELS, "annotations": LABELS, "!required": ["labels"]}
SELECTOR = {"matchLabels": LABELS, "matchExpressions": "any", "!required": ["matchLabels"]}
PROBE_HANDLER = {
    "grpc": {"port": "int", "service": "str", "!required": ["port"]},
    "tcpSocket": {"port": "int-or-str", "host": "str", "!required": ["port"]},
    "httpGet": {"port": "int-or-str", "path": "str", "host": "str", "scheme": "str", "httpHeaders": "any",
                "!required": ["port"]},
    "exec": {"command": ["str"], "!required": ["command"]},
}
PROBE = dict(PROBE_HANDLER, initialDelaySeconds="int", periodSeconds="int", timeoutSeconds="int",
             successThreshold="int", failureThreshold="int", terminationGracePeriodSeconds="int")
CONTAINER = {
    "name": "str", "image": "str", "imagePullPolicy": "str", "command": ["str"], "args": ["str"],
    "workingDir": "str",
    "env": [{"name": "str", "value": "str",
             "valueFrom": {"fieldRef": {"fieldPath": "str", "apiVersion": "str", "!required": ["fieldPath"]},
                           "configMapKeyRef": "any", "secretKeyRef": "any", "resourceFieldRef": "any"},
             "!required": ["name"]}],
    "envFrom": "any",
    "ports": [{"name": "str", "containerPort": "int", "protocol": "str", "hostPort": "int", "hostIP": "str",
               "!required": ["containerPort"]}],
    "readinessProbe": PROBE, "livenessProbe": PROBE, "startupProbe": PROBE,
    "resources": {"requests": {"cpu": "quantity", "memory": "quantity", "ephemeral-storage": "quantity"},
                  "limits": {"cpu": "quantity", "memory": "quantity", "ephemeral-storage": "quantity"}},
    "securityContext": {"allowPrivilegeEscalation": "bool", "readOnlyRootFilesystem": "bool", "privileged": "bool",
                        "runAsNonRoot": "bool", "runAsUser": "int", "runAsGroup": "int",
                        "capabilities": {"drop": ["str"], "add": ["str"]}, "seccompProfile": "any"},
    "volumeMounts": [{"name": "str", "mountPath": "str", "readOnly": "bool", "subPath": "str",
                      "!required": ["name", "mountPath"]}],
    "lifecycle": "any", "terminationMessagePath": "str", "terminationMessagePolicy": "str",
    "!required": ["name", "image"],
}
POD_SPEC = {
    "containers": [CONTAINER], "initContainers": [CONTAINER],
    "terminationGracePeriodSeconds": "int", "serviceAccountName": "str", "automountServiceAccountToken": "bool",
    "securityContext": {"runAsNonRoot": "bool", "runAsUser": "int", "runAsGroup": "int", "fsGroup": "int",
                        "seccompProfile": {"type": "str", "localhostProfile": "str", "!required": ["type"]},
                        "supplementalGroups": ["int"]},
    "volumes": [{"name": "str", "configMap": {"name": "str", "items": "any", "defaultMode": "int", "!required": ["name"]},
                 "emptyDir": {"medium": "str", "sizeLimit": "quantity"},
                 "persistentVolumeClaim": {"claimName": "str", "readOnly": "bool", "!required": ["claimName"]},
                 "secret": "any", "!required": ["name"]}],
    "affinity": "any", "topologySpreadConstraints": "any", "nodeSelector": LABELS, "tolerations": "any",
    "priorityClassName": "str", "enableServiceLinks": "bool",
    "!required": ["containers"],
}
POD_TEMPLATE = {"metadata": TEMPLATE_METADATA, "spec": POD_SPEC, "!required": ["metadata", "spec"]}


def top(api, kind, spec=None, extra=None, required=("apiVersion", "kind", "metadata")):
    s = {"apiVersion": "str", "kind": "str", "metadata": METADATA, "!required": list(required), "!api": api}
    if spec is not None:
        s["spec"] = spec
    s.update(extra or {})
    return s


SCHEMAS = {
    "Namespace": top("v1", "Namespace"),
    "ConfigMap": top("v1", "ConfigMap", extra={"data": LABELS, "binaryData": LABELS, "immutable": "bool"}),
    "Service": top("v1", "Service", {
        "type": "str", "clusterIP": "str", "selector": LABELS, "publishNotReadyAddresses": "bool",
        "sessionAffinity": "str", "ports": [{"name": "str", "port": "int", "targetPort": "int-or-str",
                                             "protocol": "str", "appProtocol": "str", "nodePort": "int",
                                             "!required": ["port"]}],
        "!required": ["ports"]}, required=("apiVersion", "kind", "metadata", "spec")),
    "StatefulSet": top("apps/v1", "StatefulSet", {
        "serviceName": "str", "replicas": "int", "podManagementPolicy": "str", "selector": SELECTOR,
        "template": POD_TEMPLATE, "updateStrategy": "any", "volumeClaimTemplates": "any",
        "persistentVolumeClaimRetentionPolicy": "any", "minReadySeconds": "int", "revisionHistoryLimit": "int",
        "!required": ["serviceName", "selector", "template"]}, required=("apiVersion", "kind", "metadata", "spec")),
    "Deployment": top("apps/v1", "Deployment", {
        "replicas": "int", "selector": SELECTOR, "template": POD_TEMPLATE, "strategy": "any",
        "minReadySeconds": "int", "revisionHistoryLimit": "int", "progressDeadlineSeconds": "int",
        "!required": ["selector", "template"]}, required=("apiVersion", "kind", "metadata", "spec")),
    "PodDisruptionBudget": top("policy/v1", "PodDisruptionBudget", {
        "minAvailable": "int-or-str", "maxUnavailable": "int-or-str", "selector": SELECTOR,
        "unhealthyPodEvictionPolicy": "str", "!required": ["selector"]},
        required=("apiVersion", "kind", "metadata", "spec")),
}
KUSTOMIZATION = {"apiVersion": "str", "kind": "str", "namespace": "str", "resources": ["str"],
                 "labels": [{"pairs": LABELS, "includeSelectors": "bool", "includeTemplates": "bool",
                             "!required": ["pairs"]}],
                 "commonLabels": LABELS, "commonAnnotations": LABELS, "namePrefix": "str", "nameSuffix": "str",
                 "images": [{"name": "str", "newName": "str", "newTag": "str", "digest": "str", "!required": ["name"]}],
                 "configMapGenerator": "any", "patches": "any", "!required": ["resources"]}
QUANTITY = re.compile(r"^[0-9]+(\.[0-9]+)?(m|k|M|G|T|Ki|Mi|Gi|Ti)?$")


def check_schema(value, schema, path, errors):
    if schema == "any":
        return
    if schema == "str":
        if not isinstance(value, str):
            errors.append(f"{path}: expected a string, got {value!r}")
    elif schema == "int":
        if not isinstance(value, int) or isinstance(value, bool):
            errors.append(f"{path}: expected an integer, got {value!r}")
    elif schema == "bool":
        if not isinstance(value, bool):
            errors.append(f"{path}: expected true/false, got {value!r}")
    elif schema == "int-or-str":
        if isinstance(value, bool) or not isinstance(value, (int, str)):
            errors.append(f"{path}: expected an integer or a name, got {value!r}")
    elif schema == "quantity":
        if isinstance(value, bool) or not (isinstance(value, int) or (isinstance(value, str) and QUANTITY.match(value))):
            errors.append(f"{path}: not a resource quantity: {value!r}")
    elif schema == LABELS:
        if not isinstance(value, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in value.items()):
            errors.append(f"{path}: expected a map of strings to strings (quote numbers), got {value!r}")
    elif isinstance(schema, list):
        if not isinstance(value, list):
            errors.append(f"{path}: expected a list, got {type(value).__name__}")
            return
        for i, item in enumerate(value):
            check_schema(item, schema[0], f"{path}[{i}]", errors)
    elif isinstance(schema, dict):
        if not isinstance(value, dict):
            errors.append(f"{path}: expected an object, got {value!r}")
            return
        for key in schema.get("!required", []):
            if key not in value:
                errors.append(f"{path}: missing required field {key!r}")
        for key, v in value.items():
            if key.startswith("!") or key not in schema:
                errors.append(f"{path}: unknown field {key!r}")
            else:
                check_schema(v, schema[key], f"{path}.{key}", errors)
    else:
        raise ValueError(f"bad schema {schema!r}")


def selects(selector, labels):
    return all(labels.get(k) == v for k, v in (selector or {}).items())


def conf_value(text, key):
    m = re.search(rf"^\s*{re.escape(key)}\s*=\s*\"?([^\"\n]*)\"?\s*$", text, re.M)
    return m.group(1) if m else None


def validate(docs, check_router_render=True):
    errors = []
    named = {}
    for i, d in enumerate(docs):
        if not isinstance(d, dict):
            errors.append(f"document {i}: not a mapping")
            continue
        kind = d.get("kind")
        where = f"{kind}/{(d.get('metadata') or {}).get('name', '?')}"
        schema = SCHEMAS.get(kind)
        if schema is None:
            errors.append(f"document {i}: kind {kind!r} is not covered by this validator")
            continue
        if d.get("apiVersion") != schema["!api"]:
            errors.append(f"{where}: apiVersion {d.get('apiVersion')!r}, expected {schema['!api']!r}")
        check_schema(d, {k: v for k, v in schema.items() if k != "!api"}, where, errors)
        key = (kind, (d.get("metadata") or {}).get("name"))
        if key in named:
            errors.append(f"{where}: defined twice")
        named[key] = d
    if errors:
        return errors

    workloads = [d for d in docs if d["kind"] in ("StatefulSet", "Deployment")]
    configmaps = {d["metadata"]["name"]: d for d in docs if d["kind"] == "ConfigMap"}
    services = {d["metadata"]["name"]: d for d in docs if d["kind"] == "Service"}

    def pod_labels(w):
        return w["spec"]["template"]["metadata"]["labels"]

    def container_ports(w):
        return [p for c in w["spec"]["template"]["spec"]["containers"] for p in c.get("ports", [])]

    for w in workloads:
        where = f"{w['kind']}/{w['metadata']['name']}"
        sel = w["spec"]["selector"]["matchLabels"]
        if not sel or not selects(sel, pod_labels(w)):
            errors.append(f"{where}: selector {sel} does not match the template labels {pod_labels(w)}")
        pod = w["spec"]["template"]["spec"]
        volumes = {v["name"]: v for v in pod.get("volumes", [])}
        # A StatefulSet's volumeClaimTemplates are volumes of its pods too (one PVC per replica).
        claims = {t.get("metadata", {}).get("name"): t for t in w["spec"].get("volumeClaimTemplates", [])}
        for name, t in claims.items():
            if not name:
                errors.append(f"{where}: a volumeClaimTemplate has no metadata.name")
            spec = t.get("spec", {})
            if not spec.get("accessModes") or "storage" not in spec.get("resources", {}).get("requests", {}):
                errors.append(f"{where}: volumeClaimTemplate {name} needs accessModes and resources.requests.storage")
        for v in volumes.values():
            if "configMap" in v and v["configMap"]["name"] not in configmaps:
                errors.append(f"{where}: volume {v['name']} references missing ConfigMap {v['configMap']['name']}")
        ports = container_ports(w)
        names = {p.get("name") for p in ports}
        numbers = {p["containerPort"] for p in ports}
        for c in pod["containers"]:
            for m in c.get("volumeMounts", []):
                if m["name"] not in volumes and m["name"] not in claims:
                    errors.append(f"{where}: container {c['name']} mounts unknown volume {m['name']}")
            for probe in ("readinessProbe", "livenessProbe", "startupProbe"):
                p = c.get(probe)
                if not p:
                    if probe != "startupProbe":
                        errors.append(f"{where}: container {c['name']} has no {probe}")
                    continue
                handlers = [h for h in PROBE_HANDLER if h in p]
                if len(handlers) != 1:
                    errors.append(f"{where}: {probe} needs exactly one handler, has {handlers}")
                    continue
                port = p[handlers[0]].get("port")
                if isinstance(port, str) and port not in names:
                    errors.append(f"{where}: {probe} port {port!r} names no container port")
                if isinstance(port, int) and port not in numbers:
                    errors.append(f"{where}: {probe} port {port} is no container port")
            res = c.get("resources", {})
            if "requests" not in res or "limits" not in res or "memory" not in res.get("limits", {}):
                errors.append(f"{where}: container {c['name']} needs resources.requests and limits.memory")
        grace = pod.get("terminationGracePeriodSeconds")
        if grace is None:
            errors.append(f"{where}: terminationGracePeriodSeconds not set")
        if w["kind"] == "StatefulSet":
            svc = services.get(w["spec"]["serviceName"])
            if svc is None or svc["spec"].get("clusterIP") != "None":
                errors.append(f"{where}: serviceName {w['spec']['serviceName']!r} is not a headless Service here")
            c = pod["containers"][0]
            args = c.get("args", [])
            env = {e["name"]: e for e in c.get("env", [])}
            if "--replica-id" not in args or args[args.index("--replica-id") + 1] != "$(POD_NAME)":
                errors.append(f"{where}: vortexd needs args --replica-id $(POD_NAME)")
            if env.get("POD_NAME", {}).get("valueFrom", {}).get("fieldRef", {}).get("fieldPath") != "metadata.name":
                errors.append(f"{where}: env POD_NAME must come from fieldRef metadata.name")
            for probe in ("readinessProbe", "livenessProbe"):
                if "grpc" not in c.get(probe, {}):
                    errors.append(f"{where}: {probe} must be the native grpc probe (grpc.health.v1)")
            cm_vol = [v for v in pod.get("volumes", []) if "configMap" in v]
            conf_text = "".join(configmaps[v["configMap"]["name"]]["data"].get("vortexd.conf", "")
                                for v in cm_vol if v["configMap"]["name"] in configmaps)
            drain = conf_value(conf_text, "drain-timeout")
            if drain is None:
                errors.append(f"{where}: the mounted vortexd.conf sets no drain-timeout")
            elif grace is not None and not grace > int(drain):
                errors.append(f"{where}: terminationGracePeriodSeconds {grace} must exceed drain-timeout {drain}")
            listen = conf_value(conf_text, "listen") or ""
            if not listen.endswith(":" + str(c.get("readinessProbe", {}).get("grpc", {}).get("port"))):
                errors.append(f"{where}: the grpc probes must target the listen port of vortexd.conf ({listen})")

    for s in services.values():
        where = f"Service/{s['metadata']['name']}"
        sel = s["spec"].get("selector")
        targets = [w for w in workloads if sel and selects(sel, pod_labels(w))]
        if not targets:
            errors.append(f"{where}: selector {sel} selects no workload")
            continue
        for p in s["spec"]["ports"]:
            tp = p.get("targetPort", p["port"])
            for w in targets:
                ports = container_ports(w)
                ok = (any(q.get("name") == tp for q in ports) if isinstance(tp, str)
                      else any(q["containerPort"] == tp for q in ports))
                if not ok:
                    errors.append(f"{where}: targetPort {tp!r} is not a port of {w['kind']}/{w['metadata']['name']}")
        if len(s["spec"]["ports"]) > 1 and not all("name" in p for p in s["spec"]["ports"]):
            errors.append(f"{where}: several ports must all be named")

    for d in docs:
        if d["kind"] == "PodDisruptionBudget":
            where = f"PodDisruptionBudget/{d['metadata']['name']}"
            if ("minAvailable" in d["spec"]) == ("maxUnavailable" in d["spec"]):
                errors.append(f"{where}: exactly one of minAvailable, maxUnavailable")
            if not any(selects(d["spec"]["selector"]["matchLabels"], pod_labels(w)) for w in workloads):
                errors.append(f"{where}: selector selects no workload")

    sts = [w for w in workloads if w["kind"] == "StatefulSet"]
    router_cm = configmaps.get("vortexd-router-config")
    if not sts or router_cm is None:
        errors.append("expected a StatefulSet and the ConfigMap vortexd-router-config")
    else:
        s = sts[0]
        ns = s["metadata"].get("namespace", "vortexd")
        conf = router_cm["data"].get("vortexd.conf", "")
        want = [f"{s['metadata']['name']}-{k}.{s['spec']['serviceName']}.{ns}.svc.cluster.local"
                for k in range(s["spec"].get("replicas", 1))]
        entries = re.findall(r"^\s*(\S+) (\S+\.svc\.cluster\.local):\d+;", conf, re.M)
        got = [host for rid, host in entries if rid != "server"]
        if got != want or any(rid != host.split(".")[0] for rid, host in entries if rid != "server"):
            errors.append(f"router config routes to {entries}, the StatefulSet's replicas are {want}")
        for host in (host for rid, host in entries if rid == "server"):
            name, namespace = host.split(".")[:2]
            if name not in services or namespace != ns or services[name]["spec"].get("clusterIP") == "None":
                errors.append(f"router's round-robin server {host} is not a ClusterIP Service of namespace {ns}")
        if check_router_render:
            import render
            rendered = yaml.safe_load(render.k8s_configmap())
            if rendered["data"]["vortexd.conf"] != conf:
                errors.append("router-configmap.yaml is stale: run deploy/nginx/render.py --k8s-configmap "
                              "-o deploy/k8s/base/router-configmap.yaml")
    return errors


def load_kustomization(directory):
    """The documents of the kustomization in `directory`, with its namespace applied; errors."""
    errors = []
    path = os.path.join(directory, "kustomization.yaml")
    with open(path) as f:
        k = yaml.safe_load(f)
    check_schema(k, KUSTOMIZATION, "Kustomization", errors)
    if k.get("apiVersion") != "kustomize.config.k8s.io/v1beta1" or k.get("kind") != "Kustomization":
        errors.append("kustomization.yaml: apiVersion/kind")
    docs = []
    listed = set()
    for r in k.get("resources", []):
        p = os.path.join(directory, r)
        listed.add(os.path.normpath(p))
        if not os.path.isfile(p):
            errors.append(f"kustomization resource {r} does not exist")
            continue
        with open(p) as f:
            for d in yaml.safe_load_all(f):
                if d is None:
                    continue
                if k.get("namespace") and d.get("kind") != "Namespace":
                    d.setdefault("metadata", {})["namespace"] = k["namespace"]
                docs.append(d)
    for name in os.listdir(directory):
        if name.endswith(".yaml") and name != "kustomization.yaml" and os.path.normpath(
                os.path.join(directory, name)) not in listed:
            errors.append(f"{name} is not listed in kustomization.yaml resources")
    ns_docs = [d for d in docs if d.get("kind") == "Namespace"]
    if k.get("namespace") and not any(d["metadata"]["name"] == k["namespace"] for d in ns_docs):
        errors.append(f"namespace {k['namespace']} is not created by a Namespace resource")
    return docs, errors


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dir")
    ap.add_argument("--rendered")
    a = ap.parse_args()
    if bool(a.dir) == bool(a.rendered):
        ap.error("give --dir or --rendered")
    if a.dir:
        docs, errors = load_kustomization(a.dir)
    else:
        with open(a.rendered) as f:
            docs = [d for d in yaml.safe_load_all(f) if d is not None]
        errors = []
    errors += validate(docs)
    for e in errors:
        print(f"error: {e}")
    kinds = sorted(f"{d.get('kind')}/{(d.get('metadata') or {}).get('name')}" for d in docs)
    print(f"{len(docs)} documents, {len(errors)} errors: {', '.join(kinds)}")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
