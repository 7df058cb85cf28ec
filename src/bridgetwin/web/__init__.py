"""The web app: FastAPI + uvicorn, a static three.js / web-ifc front end."""
