from django.urls import path

from robot import views

urlpatterns = [
    path("client/", views.robot_client, name="robot-client"),
]
