# swarmnav-train as a Job, collecting from every pod of the headless Service swarmnav-sim
# (server.yaml), with its runs on a PersistentVolumeClaim (docs/deployment.md, "Kubernetes").
#   kubectl apply -f deploy/k8s/trainer.yaml
#   kubectl logs -f job/swarmnav-train
# The trainer resolves swarmnav-sim once, when it starts: scale the Deployment first.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: swarmnav-runs
  labels:
    app.kubernetes.io/part-of: swarmnav
spec:
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 5Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: swarmnav-train
  labels:
    app.kubernetes.io/name: swarmnav-train
    app.kubernetes.io/part-of: swarmnav
spec:
  # A rerun of the same command would find the checkpoint and refuse (it needs --resume):
  # no retries; a stopped run is continued by a Job with --resume (docs/deployment.md).
  backoffLimit: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: swarmnav-train
        app.kubernetes.io/part-of: swarmnav
    spec:
      restartPolicy: Never
      terminationGracePeriodSeconds: 60  # SIGTERM: the update in progress ends with a checkpoint
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001  # the image's user swarmnav
        fsGroup: 10001  # may write the volume, may read the Secret files
      initContainers:
        # compose's depends_on: service_healthy: wait until a server behind swarmnav-sim serves.
        - name: wait-for-sim
          image: swarmnav-trainer:0.1.0
          imagePullPolicy: IfNotPresent
          command: ["sh", "-c", "until swarmnav-health swarmnav-sim:50051 --tls-ca /etc/swarmnav/tls/ca.crt --tls-server-name swarmnav-sim; do sleep 2; done"]
          resources:
            requests:
              cpu: 100m
              memory: 128Mi
            limits:
              cpu: 500m
              memory: 256Mi
          securityContext: &restricted
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tls
              mountPath: /etc/swarmnav/tls
              readOnly: true
      containers:
        - name: trainer
          image: swarmnav-trainer:0.1.0
          imagePullPolicy: IfNotPresent
          # command: the compose file's trainer command with SIM_HOST=swarmnav-sim
          # (tests/deploy/test_k8s.py checks); args: TLS. The token comes from SWARMNAV_TOKEN_FILE.
          command: ["swarmnav-train", "--env", "dns:///swarmnav-sim:50051", "--config", "configs/basic.yaml",
                    "--run-dir", "/runs/basic", "--no-progress"]
          # Each pod's certificate names swarmnav-sim; the trainer dials pod addresses.
          args: ["--tls-ca", "/etc/swarmnav/tls/ca.crt", "--tls-server-name", "swarmnav-sim"]
          env:
            - name: SWARMNAV_TOKEN_FILE
              value: /etc/swarmnav/token/token
          # The learner runs on run.device (auto: CUDA when the image's torch sees a GPU).
          # The trainer image's torch is the CPU build; for a GPU learner build one with a
          # CUDA torch and add `nvidia.com/gpu: 1` to the limits.
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              cpu: "4"
              memory: 4Gi
          securityContext: *restricted
          volumeMounts:
            - name: runs
              mountPath: /runs
            - name: token
              mountPath: /etc/swarmnav/token
              readOnly: true
            - name: tls
              mountPath: /etc/swarmnav/tls
              readOnly: true
      volumes:
        - name: runs
          persistentVolumeClaim:
            claimName: swarmnav-runs
        - name: token
          secret:
            secretName: swarmnav-token
            defaultMode: 0440
        - name: tls
          secret:
            secretName: swarmnav-tls
            defaultMode: 0440
            items:  # the CA only: the trainer never holds the servers' private key
              - key: ca.crt
                path: ca.crt
