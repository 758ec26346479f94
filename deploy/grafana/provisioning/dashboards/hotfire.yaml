# Grafana dashboard provisioning: loads Hotfire's dashboard from the folder deploy/compose.yaml
# mounts deploy/grafana/hotfire-dashboard.provisioned.json into. That file is generated from the
# import dashboard by deploy/grafana/make-provisioned.py; edit the import JSON, then rerun it.
apiVersion: 1
providers:
  - name: hotfire
    folder: Hotfire
    type: file
    # The file is the truth: edits in the UI are not kept, and the dashboard cannot be deleted.
    disableDeletion: true
    allowUiUpdates: false
    updateIntervalSeconds: 60
    options:
      path: /etc/grafana/dashboards/hotfire
      foldersFromFilesStructure: false
