# A headless Service: stable per-pod DNS names (hotfired-0.hotfired.<namespace>.svc) for the
# session-routing nginx, and the endpoints the ServiceMonitor scrapes. Clients never connect
# here directly: sessions must reach the instance holding them, which only the proxy knows.
apiVersion: v1
kind: Service
metadata:
  name: hotfired
  labels:
    app.kubernetes.io/name: hotfired
    app.kubernetes.io/part-of: hotfire
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector:
    app.kubernetes.io/name: hotfired
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: grpc
    - name: metrics
      port: 9464
      targetPort: metrics
