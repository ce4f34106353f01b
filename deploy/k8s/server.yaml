# The simulators: a Deployment of swarmnav-server pods behind the headless Service
# swarmnav-sim, whose name resolves to every ready pod, so that the trainer's
# --env dns:///swarmnav-sim:50051 collects from all of them (trainer.yaml; docs/deployment.md,
# "Kubernetes"). Before applying, create the two Secrets it mounts:
#   kubectl create secret generic swarmnav-token --from-file=token=./token
#   kubectl create secret generic swarmnav-tls --from-file=tls.crt=certs/server.pem \
#       --from-file=tls.key=certs/server-key.pem --from-file=ca.crt=certs/ca.pem
# The server certificate must name swarmnav-sim (the trainer and the probes check that name).
#   kubectl apply -f deploy/k8s/server.yaml
#   kubectl scale deployment/swarmnav-server --replicas=4
apiVersion: apps/v1
kind: Deployment
metadata:
  name: swarmnav-server
  labels:
    app.kubernetes.io/name: swarmnav-server
    app.kubernetes.io/part-of: swarmnav
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: swarmnav-server
  template:
    metadata:
      labels:
        app.kubernetes.io/name: swarmnav-server
        app.kubernetes.io/part-of: swarmnav
    spec:
      terminationGracePeriodSeconds: 15  # compose's stop_grace_period: SIGTERM drains open calls
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001  # the image's user swarmnav
        fsGroup: 10001  # the Secret files below are readable by the group, by no one else
      containers:
        - name: server
          image: swarmnav-server:0.1.0
          imagePullPolicy: IfNotPresent
          # command: the compose file's sim command (tests/deploy/test_k8s.py checks);
          # args: the TLS flags. The token comes from SWARMNAV_TOKEN_FILE.
          command: ["swarmnav-server", "--host", "0.0.0.0", "--port", "50051", "--viewer-port", "8080"]
          args: ["--tls-cert", "/etc/swarmnav/tls/tls.crt", "--tls-key", "/etc/swarmnav/tls/tls.key"]
          env:
            - name: SWARMNAV_TOKEN_FILE
              value: /etc/swarmnav/token/token
          ports:
            - name: grpc
              containerPort: 50051
            - name: viewer
              containerPort: 8080
          # The image's HEALTHCHECK (swarmnav-health asks grpc.health.v1), over TLS: a
          # kubelet grpc probe cannot speak TLS. Health needs no token. Not ready = not in
          # swarmnav-sim's DNS answer.
          startupProbe:
            exec: &health
              command: ["swarmnav-health", "127.0.0.1:50051",
                        "--tls-ca", "/etc/swarmnav/tls/ca.crt", "--tls-server-name", "swarmnav-sim"]
            periodSeconds: 5
            timeoutSeconds: 5
            failureThreshold: 6  # 30 s to start, the HEALTHCHECK's start period
          readinessProbe:
            exec: *health
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          livenessProbe:
            exec: *health
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          # One server process steps its sessions on one core (--processes N for more).
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: token
              mountPath: /etc/swarmnav/token
              readOnly: true
            - name: tls
              mountPath: /etc/swarmnav/tls
              readOnly: true
      volumes:
        - name: token
          secret:
            secretName: swarmnav-token
            defaultMode: 0440
        - name: tls
          secret:
            secretName: swarmnav-tls
            defaultMode: 0440
---
# Headless (clusterIP: None): DNS answers with every ready pod's address, not one virtual
# IP, so the trainer opens its sessions on each server (trainer/swarmnav_trainer/addresses.py).
apiVersion: v1
kind: Service
metadata:
  name: swarmnav-sim
  labels:
    app.kubernetes.io/name: swarmnav-server
    app.kubernetes.io/part-of: swarmnav
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: swarmnav-server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
    - name: viewer
      port: 8080
      targetPort: viewer
