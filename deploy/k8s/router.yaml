# The secured Zenoh router: QUIC on UDP 7447 (what every client uses) and TLS on TCP 7447 (for
# the probes and TCP-only networks), login against credentials.txt, access control with one
# role per kind of process (deploy/zenoh/make-router-config.sh). Every client connects to
# quic/perimeter-router:7447, a name the router's certificate carries.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: perimeter-router
spec:
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: perimeter-router
  template:
    metadata:
      labels:
        app.kubernetes.io/name: perimeter-router
    spec:
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: router
          image: perimeter
          args: ["router", "-c", "/etc/perimeter/certs/router.json5"]
          env:
            - name: RUST_LOG
              value: info
          ports:
            - name: zenoh-quic
              containerPort: 7447
              protocol: UDP
            - name: zenoh-tls
              containerPort: 7447
              protocol: TCP
          readinessProbe:
            tcpSocket:
              port: zenoh-tls
            periodSeconds: 5
          livenessProbe:
            tcpSocket:
              port: zenoh-tls
            periodSeconds: 10
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: router
              mountPath: /etc/perimeter/certs
              readOnly: true
      volumes:
        - name: router
          secret:
            secretName: perimeter-router
            defaultMode: 0440
---
apiVersion: v1
kind: Service
metadata:
  name: perimeter-router
spec:
  selector:
    app.kubernetes.io/name: perimeter-router
  ports:
    - name: zenoh-quic
      port: 7447
      targetPort: zenoh-quic
      protocol: UDP
    - name: zenoh-tls
      port: 7447
      targetPort: zenoh-tls
      protocol: TCP
