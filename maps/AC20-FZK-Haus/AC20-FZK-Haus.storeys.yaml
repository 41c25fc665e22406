model: AC20-FZK-Haus
ifc: "/work/shared/data/ifc/AC20-FZK-Haus.ifc"
schema: IFC4
frame_id: "map"
resolution: 0.05
origin: [-1.549876, -1.549896, 0.0]
width: 301
height: 261
cut_height: 0.3
storeys:
  - name: "Erdgeschoss"
    id: Erdgeschoss
    elevation: 0.0
    map: AC20-FZK-Haus_Erdgeschoss.yaml
    semantics: AC20-FZK-Haus_Erdgeschoss.json
    preview: AC20-FZK-Haus_Erdgeschoss.png
  - name: "Dachgeschoss"
    id: Dachgeschoss
    elevation: 2.7
    map: AC20-FZK-Haus_Dachgeschoss.yaml
    semantics: AC20-FZK-Haus_Dachgeschoss.json
    preview: AC20-FZK-Haus_Dachgeschoss.png
