# The defender agents: a StatefulSet, so each pod keeps its name (perimeter-agent-0, -1, ...)
# and that name is its defender id and its user on the router. The replicas share one robot
# class (v_D, s); a fleet of several classes is one StatefulSet per class.
#
# Each agent sees only its own credentials: an init container, which alone mounts the Secret
# of every agent, copies the pod's own client file into a memory volume, and the agent
# mounts only that volume. So an agent can publish only under its own id.
apiVersion: v1
kind: Service
metadata:
  name: perimeter-agent
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: perimeter-agent
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: perimeter-agent
spec:
  serviceName: perimeter-agent
  replicas: 5
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: perimeter-agent
  template:
    metadata:
      labels:
        app.kubernetes.io/name: perimeter-agent
    spec:
      automountServiceAccountToken: false
      # SIGTERM: the agent announces that it leaves and the coordinator re-plans at once.
      terminationGracePeriodSeconds: 5
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      initContainers:
        - name: own-credentials
          image: perimeter
          command:
            ["/bin/sh", "-c",
             "cp /etc/perimeter/all/client-$(POD_NAME).json5 /run/perimeter/client.json5 || { echo 'no credentials for defender $(POD_NAME): add it with make-dev-certs.sh --agents (docs/deploy.md)'; exit 1; }"]
          env:
            - name: POD_NAME
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: all-credentials
              mountPath: /etc/perimeter/all
              readOnly: true
            - name: own-credentials
              mountPath: /run/perimeter
      containers:
        - name: agent
          image: perimeter
          args: ["agent", "--id", "$(POD_NAME)", "-c", "/run/perimeter/client.json5"]
          env:
            - name: POD_NAME
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
            - name: PERIMETER_MAX_SPEED
              value: "8.5"
            - name: PERIMETER_GUARD
              value: "0.5"
            - name: RUST_LOG
              value: info
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: ca
              mountPath: /etc/perimeter/certs
              readOnly: true
            - name: own-credentials
              mountPath: /run/perimeter
              readOnly: true
      volumes:
        - name: ca
          secret:
            secretName: perimeter-ca
        - name: all-credentials
          secret:
            secretName: perimeter-clients
            defaultMode: 0440
        - name: own-credentials
          emptyDir:
            medium: Memory
            sizeLimit: 1Mi
