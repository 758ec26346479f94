# nginx routing runs over the hotfired StatefulSet (docs/scaling.md): hash on x-hotfire-run-id,
# pinned by x-hotfire-instance. Its configuration is deploy/nginx/ as a ConfigMap:
#   kubectl create configmap hotfire-nginx --from-file=deploy/nginx/nginx.conf \
#     --from-file=deploy/nginx/hotfire-grpc.conf --from-file=deploy/nginx/upstreams.conf
# and its TLS certificate as a TLS Secret (what benches outside the cluster connect to):
#   kubectl create secret tls hotfire-nginx-tls --cert=server.crt --key=server.key
# upstreams.conf names the pods hotfired-0..2.hotfired (make-upstreams.py writes it; change it
# with the replica count). nginx 1.22 resolves those names at start and on reload only: after a
# hotfired pod is recreated (new IP), reload nginx (kubectl rollout restart deployment/hotfire-nginx,
# which keeps serving: two replicas, one at a time).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: hotfire-nginx
  labels:
    app.kubernetes.io/name: hotfire-nginx
    app.kubernetes.io/part-of: hotfire
spec:
  replicas: 2
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: hotfire-nginx
  template:
    metadata:
      labels:
        app.kubernetes.io/name: hotfire-nginx
        app.kubernetes.io/part-of: hotfire
    spec:
      # A stream in progress keeps its nginx until it ends; on a rollout the old pod stops
      # taking new requests and its streams break when it exits: the clients resume on the
      # other replica (same routing, same hotfired).
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 101
        runAsGroup: 101
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: nginx
          image: hotfire-nginx:1.22.1
          imagePullPolicy: IfNotPresent
          ports:
            - name: grpc
              containerPort: 50051
          readinessProbe:
            tcpSocket:
              port: grpc
            periodSeconds: 5
          livenessProbe:
            tcpSocket:
              port: grpc
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests:
              cpu: 250m
              memory: 64Mi
            limits:
              memory: 256Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: config
              mountPath: /etc/nginx/hotfire
              readOnly: true
            - name: tls
              mountPath: /etc/nginx/hotfire-tls
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: config
          configMap:
            name: hotfire-nginx
        - name: tls
          secret:
            secretName: hotfire-nginx-tls
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi
---
apiVersion: v1
kind: Service
metadata:
  name: hotfire
  labels:
    app.kubernetes.io/name: hotfire-nginx
    app.kubernetes.io/part-of: hotfire
spec:
  selector:
    app.kubernetes.io/name: hotfire-nginx
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
