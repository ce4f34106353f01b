"""deploy/k8s/: valid by the Kubernetes schemas (kubernetes-validate's bundled copies, no
network), the same commands as docker-compose.yml, the image's health check as probes, a
headless Service the trainer names, credentials from Secrets, and resources on every
container. The RayCluster (a KubeRay custom resource, for which kubernetes-validate has no
schema) is checked against a schema of the fields it uses, its pod templates against
Kubernetes' own."""

from __future__ import annotations

import copy
import re
from collections.abc import Iterator
from typing import Any

import jsonschema
import kubernetes_validate
import pytest
import yaml
from deploy_files import REPO, dockerfile_stages, healthcheck_command, interpolate
from swarmnav_trainer.addresses import DNS_PREFIX, split_host_port

K8S = REPO / "deploy" / "k8s"
CORE_FILES = ("server.yaml", "trainer.yaml")  # resources of Kubernetes itself
RAYCLUSTER_FILE = "raycluster.yaml"
K8S_VERSION = "1.30.0"  # the oldest Kubernetes the manifests are checked against
SERVICE = "swarmnav-sim"
TOKEN_SECRET, TLS_SECRET = "swarmnav-token", "swarmnav-tls"
#: The flags a container may add (as ``args``) to the compose file's command, and the
#: key of the TLS Secret each one names.
CREDENTIAL_FLAGS = {
    "swarmnav-server": {"--tls-cert": "tls.crt", "--tls-key": "tls.key"},
    "swarmnav-train": {"--tls-ca": "ca.crt", "--tls-server-name": None},
}

# The RayCluster fields the example uses, as KubeRay's CRD (ray.io/v1) defines them; each
# ``template`` is a PodTemplateSpec, checked against Kubernetes' schema separately.
_TEMPLATE = {"type": "object", "required": ["spec"]}
_START_PARAMS = {"type": "object", "additionalProperties": {"type": "string"}}
RAYCLUSTER_SCHEMA = {
    "type": "object",
    "required": ["apiVersion", "kind", "metadata", "spec"],
    "properties": {
        "apiVersion": {"const": "ray.io/v1"},
        "kind": {"const": "RayCluster"},
        "metadata": {"type": "object", "required": ["name"]},
        "spec": {
            "type": "object",
            "required": ["headGroupSpec"],
            "additionalProperties": False,
            "properties": {
                "rayVersion": {"type": "string"},
                "headGroupSpec": {
                    "type": "object",
                    "required": ["template"],
                    "additionalProperties": False,
                    "properties": {
                        "serviceType": {"enum": ["ClusterIP", "NodePort", "LoadBalancer"]},
                        "rayStartParams": _START_PARAMS,
                        "template": _TEMPLATE,
                    },
                },
                "workerGroupSpecs": {
                    "type": "array",
                    "items": {
                        "type": "object",
                        "required": ["groupName", "template"],
                        "additionalProperties": False,
                        "properties": {
                            "groupName": {"type": "string"},
                            "replicas": {"type": "integer", "minimum": 0},
                            "minReplicas": {"type": "integer", "minimum": 0},
                            "maxReplicas": {"type": "integer", "minimum": 0},
                            "rayStartParams": _START_PARAMS,
                            "template": _TEMPLATE,
                        },
                    },
                },
            },
        },
    },
}


def documents(name: str) -> list[dict[str, Any]]:
    return [doc for doc in yaml.safe_load_all((K8S / name).read_text(encoding="utf-8")) if doc]


def resource(kind: str) -> dict[str, Any]:
    """The one resource of ``kind`` in deploy/k8s."""
    found = [doc for name in (*CORE_FILES, RAYCLUSTER_FILE) for doc in documents(name) if doc["kind"] == kind]
    assert len(found) == 1, f"{len(found)} resources of kind {kind}"
    return found[0]


def pod_templates(doc: dict[str, Any]) -> Iterator[dict[str, Any]]:
    """The pod templates of a Deployment, a Job or a RayCluster (head, then each worker group)."""
    spec = doc["spec"]
    if "template" in spec:
        yield spec["template"]
    if "headGroupSpec" in spec:
        yield spec["headGroupSpec"]["template"]
        yield from (group["template"] for group in spec.get("workerGroupSpecs", []))


def containers(doc: dict[str, Any]) -> Iterator[tuple[dict[str, Any], dict[str, Any]]]:
    """(pod spec, container) for every container and init container of ``doc``'s pods."""
    for template in pod_templates(doc):
        pod = template["spec"]
        for container in [*pod.get("initContainers", []), *pod["containers"]]:
            yield pod, container


def main_container(kind: str) -> dict[str, Any]:
    (container,) = resource(kind)["spec"]["template"]["spec"]["containers"]
    return container


def validate(doc: dict[str, Any]) -> None:
    kubernetes_validate.validate(doc, K8S_VERSION, strict=True)


def raycluster_errors(doc: dict[str, Any]) -> list[str]:
    """The RayCluster's errors: its fields, then each pod template as a core v1 PodTemplate."""
    errors = [f"{'/'.join(map(str, e.absolute_path))}: {e.message}"
              for e in jsonschema.Draft202012Validator(RAYCLUSTER_SCHEMA).iter_errors(doc)]  # fmt: skip
    if errors:
        return errors
    for template in pod_templates(doc):
        wrapped = {"apiVersion": "v1", "kind": "PodTemplate", "metadata": {"name": "t"}, "template": template}
        try:
            validate(wrapped)
        except kubernetes_validate.ValidationError as error:
            errors.append(str(error).splitlines()[0])
    return errors


@pytest.mark.parametrize(
    ("name", "index"), [(name, index) for name in CORE_FILES for index in range(len(documents(name)))]
)
def test_each_manifest_is_valid_by_the_kubernetes_schemas(name: str, index: int) -> None:
    validate(documents(name)[index])  # raises kubernetes_validate.ValidationError, naming the field


def test_the_schema_check_catches_a_broken_manifest() -> None:
    """The check above can fail: a misspelt key and a wrong type are reported."""
    deployment = copy.deepcopy(resource("Deployment"))
    container = deployment["spec"]["template"]["spec"]["containers"][0]
    container["readinesProbe"] = container.pop("readinessProbe")
    with pytest.raises(kubernetes_validate.ValidationError, match="readinesProbe"):
        validate(deployment)
    job = copy.deepcopy(resource("Job"))
    job["spec"]["backoffLimit"] = "none"
    with pytest.raises(kubernetes_validate.ValidationError, match="none"):
        validate(job)


def test_the_raycluster_is_valid_by_its_fields_and_kubernetes_pod_templates() -> None:
    ray = resource("RayCluster")
    assert raycluster_errors(ray) == []
    assert len(list(pod_templates(ray))) == 1 + len(ray["spec"]["workerGroupSpecs"])
    images = {c["image"] for _, c in containers(ray)}
    assert images == {main_container("Job")["image"]}  # the trainer image


def test_the_raycluster_check_catches_a_broken_one() -> None:
    ray = resource("RayCluster")
    misspelt = copy.deepcopy(ray)
    group = misspelt["spec"]["workerGroupSpecs"][0]
    group["replica"] = group.pop("replicas")
    assert any("replica" in error for error in raycluster_errors(misspelt))
    bad_pod = copy.deepcopy(ray)
    bad_pod["spec"]["headGroupSpec"]["template"]["spec"]["containers"][0]["imagee"] = "x"
    assert any("imagee" in error for error in raycluster_errors(bad_pod))


@pytest.fixture(scope="module")
def compose_services() -> dict[str, Any]:
    """docker-compose.yml's services, its variables at their defaults except that the
    trainer names this Service (SIM_HOST), as a compose network's ``sim``."""
    compose = yaml.safe_load((REPO / "docker-compose.yml").read_text(encoding="utf-8"))
    return interpolate(compose["services"], {"SIM_HOST": SERVICE})


@pytest.mark.parametrize(("kind", "service"), [("Deployment", "sim"), ("Job", "trainer")])
def test_each_command_is_the_compose_files_and_args_add_only_credentials(
    kind: str, service: str, compose_services: dict[str, Any]
) -> None:
    container = main_container(kind)
    assert container["command"] == compose_services[service]["command"]
    assert container["image"] == compose_services[service]["image"]
    allowed = CREDENTIAL_FLAGS[container["command"][0]]
    args = container.get("args", [])
    assert len(args) % 2 == 0 and set(args[::2]) <= set(allowed), args


def test_the_probes_are_the_images_healthcheck_over_tls() -> None:
    server = dockerfile_stages(REPO / "Dockerfile")["server"]
    healthcheck = healthcheck_command(server.last("HEALTHCHECK"))
    container = main_container("Deployment")
    probes = [container[name] for name in ("startupProbe", "readinessProbe", "livenessProbe")]
    command = probes[0]["exec"]["command"]
    assert all(probe["exec"]["command"] == command for probe in probes)
    assert command[: len(healthcheck)] == healthcheck
    assert flag_values(command[len(healthcheck) :]) == {
        "--tls-ca": tls_path(container, "ca.crt"),
        "--tls-server-name": SERVICE,
    }
    port = next(p["containerPort"] for p in container["ports"] if p["name"] == "grpc")
    assert healthcheck[-1] == f"127.0.0.1:{port}" and str(port) in container["command"]


def test_the_headless_service_selects_the_servers_and_the_trainer_names_it() -> None:
    service, deployment = resource("Service"), resource("Deployment")
    assert service["metadata"]["name"] == SERVICE
    assert service["spec"]["clusterIP"] == "None"  # DNS answers with every ready pod
    assert not service["spec"].get("publishNotReadyAddresses", False)  # ... once its probe passes
    labels = deployment["spec"]["template"]["metadata"]["labels"]
    selector = service["spec"]["selector"]
    assert selector.items() <= labels.items()
    assert deployment["spec"]["selector"]["matchLabels"].items() <= labels.items()
    ports = {p["name"]: p for p in main_container("Deployment")["ports"]}
    grpc = next(p for p in service["spec"]["ports"] if p["targetPort"] == "grpc")
    assert grpc["port"] == ports["grpc"]["containerPort"]
    command = main_container("Job")["command"]
    target = command[command.index("--env") + 1]
    assert target.startswith(DNS_PREFIX)
    assert split_host_port(target.removeprefix(DNS_PREFIX)) == (SERVICE, grpc["port"])


def flag_values(words: list[str]) -> dict[str, str]:
    assert len(words) % 2 == 0, words
    return dict(zip(words[::2], words[1::2], strict=True))


def secret_files(pod: dict[str, Any], container: dict[str, Any]) -> dict[str, tuple[str, str]]:
    """Path in ``container`` → (Secret name, key) of each Secret file mounted there."""
    volumes = {v["name"]: v["secret"] for v in pod.get("volumes", []) if "secret" in v}
    files = {}
    for mount in container.get("volumeMounts", []):
        secret = volumes.get(mount["name"])
        if secret is None:
            continue
        keys = [item["key"] for item in secret["items"]] if "items" in secret else ["*"]
        for key in keys:
            files[f"{mount['mountPath']}/{key}"] = (secret["secretName"], key)
    return files


def tls_path(container: dict[str, Any], key: str) -> str:
    (path,) = [m["mountPath"] for m in container["volumeMounts"] if m["name"] == "tls"]
    return f"{path}/{key}"


def secret_at(files: dict[str, tuple[str, str]], path: str) -> tuple[str, str]:
    """The (Secret, key) that ``path`` is: an item, or a key of a whole Secret's folder."""
    if path in files:
        return files[path]
    folder, _, key = path.rpartition("/")
    secret, whole = files.get(f"{folder}/*", (None, None))
    assert whole == "*", f"{path}: no Secret file mounted there"
    return secret, key


@pytest.mark.parametrize("kind", ["Deployment", "Job", "RayCluster"])
def test_the_token_and_tls_files_come_from_the_secrets(kind: str) -> None:
    for pod, container in containers(resource(kind)):
        files = secret_files(pod, container)
        command = [*container.get("command", []), *container.get("args", [])]
        if command[:2] == ["sh", "-c"]:
            command = command[:2] + command[2].split()
        env = {e["name"]: e.get("value") for e in container.get("env", [])}
        if "SWARMNAV_TOKEN_FILE" in env:
            assert secret_at(files, env["SWARMNAV_TOKEN_FILE"]) == (TOKEN_SECRET, "token")
        elif kind != "Job" or container["name"] != "wait-for-sim":  # health needs no token
            raise AssertionError(f"{kind} {container['name']}: no SWARMNAV_TOKEN_FILE")
        flags = {**CREDENTIAL_FLAGS["swarmnav-server"], **CREDENTIAL_FLAGS["swarmnav-train"]}
        for index, word in enumerate(command[:-1]):
            if flags.get(word):
                assert secret_at(files, command[index + 1]) == (TLS_SECRET, flags[word]), word
        if container["name"] != "server":  # only the servers hold their private key
            tls_keys = {key for secret, key in files.values() if secret == TLS_SECRET}
            assert not tls_keys & {"tls.key", "*"}, (container["name"], tls_keys)


def test_the_secrets_are_the_ones_the_walkthrough_creates() -> None:
    doc = (REPO / "docs" / "deployment.md").read_text(encoding="utf-8")
    for secret, keys in {TOKEN_SECRET: ["token"], TLS_SECRET: ["tls.crt", "tls.key", "ca.crt"]}.items():
        create = re.search(rf"kubectl create secret generic {secret}\b(?:[^\n]*\\\n)*[^\n]*", doc)
        assert create, f"docs/deployment.md: no `kubectl create secret generic {secret}`"
        assert all(f"--from-file={key}=" in create.group(0) for key in keys), create.group(0)


_UNITS = {"m": 1e-3, "": 1, "k": 1e3, "M": 1e6, "G": 1e9, "Ki": 2**10, "Mi": 2**20, "Gi": 2**30}


def quantity(value: str | int) -> float:
    """A Kubernetes quantity (``500m``, ``2``, ``512Mi``) as a number."""
    number, unit = re.fullmatch(r"([0-9.]+)([A-Za-z]*)", str(value)).groups()
    return float(number) * _UNITS[unit]


@pytest.mark.parametrize("kind", ["Deployment", "Job", "RayCluster"])
def test_every_container_requests_and_limits_cpu_and_memory(kind: str) -> None:
    for _, container in containers(resource(kind)):
        resources = container["resources"]
        for name in ("cpu", "memory"):
            request, limit = resources["requests"][name], resources["limits"][name]
            assert quantity(request) <= quantity(limit), f"{container['name']}: {name} {request} > {limit}"


def test_the_deploy_folder_holds_only_the_checked_files() -> None:
    assert sorted(p.name for p in K8S.iterdir()) == sorted([*CORE_FILES, RAYCLUSTER_FILE])

