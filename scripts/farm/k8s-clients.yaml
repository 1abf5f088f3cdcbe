# dtracer render clients as a Kubernetes Deployment: each replica is one
# single-threaded dtracer_client (one CPU) that waits for the server and
# reconnects after a drop. Scale with `kubectl scale deployment/dtracer-clients
# --replicas=N`.
#
#   kubectl create secret generic dtracer-token --from-literal=token=secret
#   kubectl apply -f scripts/farm/k8s-clients.yaml
#
# The image is scripts/farm/Containerfile's (Debian 12 and the dtracer-client
# package; its entry point is `dtracer_client --retry`). The server runs
# outside the cluster with `--listen 0.0.0.0 --port 7000`; set DTRACER_SERVER
# to its address.
# A Deployment restarts a container that exits (with the kubelet's back-off),
# so after a server's QUIT the client starts again and waits for the next
# server, like the systemd unit.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: dtracer-clients
  labels:
    app: dtracer-client
spec:
  replicas: 16
  selector:
    matchLabels:
      app: dtracer-client
  template:
    metadata:
      labels:
        app: dtracer-client
    spec:
      # SIGTERM ends a client's session at its next packet boundary.
      terminationGracePeriodSeconds: 30
      containers:
        - name: client
          image: registry.example/dtracer-client:0.1.0
          # Kubernetes fills in $(VAR) from env below.
          args: ["$(DTRACER_SERVER)", "$(DTRACER_PORT)"]
          env:
            - name: DTRACER_SERVER
              value: render-host.example
            - name: DTRACER_PORT
              value: "7000"
            - name: DTRACER_TOKEN
              valueFrom:
                secretKeyRef:
                  name: dtracer-token
                  key: token
          resources:
            requests:
              cpu: "1"
              memory: 1Gi
            limits:
              cpu: "1"
              memory: 2Gi
          securityContext:
            runAsNonRoot: true
            runAsUser: 65534
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
