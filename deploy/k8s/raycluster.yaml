# An example Ray cluster for an RLlib path, on KubeRay (its operator must be installed: it
# defines ray.io/v1). Not applied by the steps in docs/deployment.md: apply it on its own.
#
# Head and workers run the trainer image, which must then hold Ray and RLlib at
# spec.rayVersion (e.g. an image built FROM swarmnav-trainer:0.1.0 that pip installs
# 'ray[rllib]' at that version). Ray's environment runners reach the simulators as the
# trainer does, at dns:///swarmnav-sim:50051 (server.yaml), with the same token and CA.
#
# A job is submitted to the head's dashboard port (KubeRay names its Service
# <cluster name>-head-svc):
#   kubectl apply -f deploy/k8s/raycluster.yaml
#   kubectl port-forward service/swarmnav-ray-head-svc 8265:8265
#   ray job submit --address http://127.0.0.1:8265 -- python -m MODULE --env dns:///swarmnav-sim:50051 ...
# where MODULE is the RLlib entry point's module. `ray job logs` / `ray job stop` follow it.
apiVersion: ray.io/v1
kind: RayCluster
metadata:
  name: swarmnav-ray
  labels:
    app.kubernetes.io/name: swarmnav-ray
    app.kubernetes.io/part-of: swarmnav
spec:
  rayVersion: "2.60.0"  # the Ray version installed in the image
  headGroupSpec:
    serviceType: ClusterIP
    rayStartParams:
      dashboard-host: "0.0.0.0"
      num-cpus: "0"  # the head schedules; the workers run the environment runners and learner
    template:
      spec:
        securityContext: &pod-security
          runAsNonRoot: true
          runAsUser: 10001  # the image's user swarmnav
          fsGroup: 10001
        containers:
          - name: ray-head
            image: swarmnav-trainer:0.1.0
            imagePullPolicy: IfNotPresent
            env: &credentials
              - name: SWARMNAV_TOKEN_FILE
                value: /etc/swarmnav/token/token
            ports:
              - name: gcs
                containerPort: 6379
              - name: dashboard
                containerPort: 8265
              - name: client
                containerPort: 10001
            resources:
              requests:
                cpu: "1"
                memory: 2Gi
              limits:
                cpu: "2"
                memory: 4Gi
            volumeMounts: &mounts
              - name: shm  # Ray's object store lives in /dev/shm
                mountPath: /dev/shm
              - name: token
                mountPath: /etc/swarmnav/token
                readOnly: true
              - name: tls
                mountPath: /etc/swarmnav/tls
                readOnly: true
        volumes: &volumes
          - name: shm
            emptyDir:
              medium: Memory
              sizeLimit: 2Gi
          - name: token
            secret:
              secretName: swarmnav-token
              defaultMode: 0440
          - name: tls
            secret:
              secretName: swarmnav-tls
              defaultMode: 0440
              items:
                - key: ca.crt
                  path: ca.crt
  workerGroupSpecs:
    - groupName: workers
      replicas: 2
      minReplicas: 1
      maxReplicas: 8
      rayStartParams: {}
      template:
        spec:
          securityContext: *pod-security
          containers:
            - name: ray-worker
              image: swarmnav-trainer:0.1.0
              imagePullPolicy: IfNotPresent
              env: *credentials
              resources:
                requests:
                  cpu: "2"
                  memory: 4Gi
                limits:
                  cpu: "4"
                  memory: 8Gi
              volumeMounts: *mounts
          volumes: *volumes
