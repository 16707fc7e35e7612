# The coordinator: plans the agents that join, issues their leases, serves the status.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: perimeter-coordinator
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: perimeter-coordinator
  template:
    metadata:
      labels:
        app.kubernetes.io/name: perimeter-coordinator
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
        - name: coordinator
          image: perimeter
          args:
            ["coordinator", "/etc/perimeter/scenario/scenario.toml",
             "-c", "/etc/perimeter/zenoh/client-coordinator.json5"]
          env:
            - name: RUST_LOG
              value: info
          readinessProbe:
            exec:
              command:
                ["perimeter", "status", "--timeout", "3",
                 "-c", "/etc/perimeter/zenoh/client-coordinator.json5"]
            periodSeconds: 10
            timeoutSeconds: 8
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: scenario
              mountPath: /etc/perimeter/scenario
              readOnly: true
            - name: ca
              mountPath: /etc/perimeter/certs
              readOnly: true
            - name: credentials
              mountPath: /etc/perimeter/zenoh
              readOnly: true
      volumes:
        - name: scenario
          configMap:
            name: perimeter-scenario
        - name: ca
          secret:
            secretName: perimeter-ca
        - name: credentials
          secret:
            secretName: perimeter-clients
            defaultMode: 0440
            items:
              - key: client-coordinator.json5
                path: client-coordinator.json5
